"""What is particular to the deep models, ``ours`` and its ablations and ``dme`` (tiny
budgets, small data; the contract every model keeps is test_contract.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from robobarista_core.errors import ConfigError
from robobarista_core.learning import load, model_class
from robobarista_core.learning.base import PoolModel, TransferModel
from robobarista_core.learning.models.common import neural
from robobarista_core.learning.models.common.configuration import AutoencoderConfig
from robobarista_core.learning.models.common.neural import denormals_flushed
from robobarista_core.learning.models.deep.configuration import DeepConfig
from robobarista_core.learning.models.dme.configuration import DMEConfig
from robobarista_core.learning.training_data import InsufficientDataError, NoiseConfig, prepare
from robobarista_core.synth import SynthConfig, generate


def _tiny(name: str, **changes: object) -> TransferModel:
    if name == "dme":
        options: dict[str, object] = {"epochs": 6, "patience": 3, **changes}
        return model_class(name)(DMEConfig(**options))  # type: ignore[arg-type]
    options = {
        "epochs": 4,
        "patience": 2,
        "ensemble": 1,
        "pretrain": AutoencoderConfig(epochs=1),
        **changes,
    }
    return model_class(name)(DeepConfig(**options))  # type: ignore[arg-type]


def test_experts_pool_is_the_expert_demonstrations(small_split):
    model = _tiny("ours-experts").fit(small_split[0])
    assert isinstance(model, PoolModel)
    experts = {hash(d.trajectory) for d in small_split[0].demonstrations("expert")}
    assert {hash(t) for t in model.pool_} == experts


def test_fit_leaves_the_global_torch_generator_alone(small_split):
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    _tiny("ours").fit(small_split[0])
    np.testing.assert_array_equal(torch.rand(3).numpy(), expected.numpy())


@pytest.mark.parametrize("name", ["ours", "dme"])
def test_a_one_thread_fit_stays_on_one_torch_thread(name, small_split):
    """The DTW-MT kernels (numba, OpenMP) must not leave torch on every core: a fit on
    one thread trained on two, at about twice the CPU (can only fail on 2+ cores)."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        _tiny(name).fit(small_split[0])
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(previous)


def _subnormal_survives() -> bool:
    """Whether this thread keeps a subnormal float through arithmetic (off when flushed)."""
    return bool((torch.tensor([1e-39], dtype=torch.float32) * 1.0).item() != 0.0)


@pytest.mark.parametrize("name", ["ours", "dme"])
def test_a_fit_flushes_subnormal_floats_and_turns_it_off_after(name, small_split, monkeypatch):
    """Adam's moments decay into subnormals, on which the CPU runs ~10x slower: a fit runs
    with them flushed to zero, and leaves the caller's arithmetic as it found it."""
    model = _tiny(name)
    seen: list[bool] = []
    fit_body = type(model)._fit

    def observed(self, train):
        seen.append(_subnormal_survives())
        return fit_body(self, train)

    monkeypatch.setattr(type(model), "_fit", observed)
    assert _subnormal_survives()
    model.fit(small_split[0])
    assert seen == [False]
    assert _subnormal_survives()


def test_subnormals_come_back_when_the_flushed_block_raises():
    with pytest.raises(RuntimeError, match="boom"), denormals_flushed():
        assert not _subnormal_survives()
        raise RuntimeError("boom")
    assert _subnormal_survives()


def test_the_multi_tensor_adam_steps_as_torchs_one_tensor_adam():
    def trained(make_optimiser) -> list[torch.Tensor]:
        torch.manual_seed(0)
        net = torch.nn.Sequential(torch.nn.Linear(50, 16), torch.nn.ReLU(), torch.nn.Linear(16, 1))
        optimiser = make_optimiser(net.parameters())
        x, y = torch.randn(32, 50), torch.rand(32)
        for _ in range(20):
            loss = torch.nn.functional.binary_cross_entropy_with_logits(net(x).squeeze(-1), y)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        return [p.detach() for p in net.parameters()]

    ours = trained(lambda params: neural.adam(params, 3e-3, 1e-4))
    reference = trained(
        lambda params: torch.optim.Adam(params, lr=3e-3, weight_decay=1e-4, foreach=False)
    )
    for a, b in zip(ours, reference, strict=True):
        assert torch.equal(a, b)


def test_ours_experts_needs_experts():
    data = generate(SynthConfig(objects=8, seed=2, with_experts=False))
    with pytest.raises(InsufficientDataError, match="expert"):
        _tiny("ours-experts").fit(data.split(1)[0])


def test_configs_are_validated_and_round_trip_json():
    with pytest.raises(ConfigError, match="dropout"):
        DeepConfig(dropout=1.5)
    with pytest.raises(ConfigError, match="h2"):
        DeepConfig(h2=0)
    with pytest.raises(ConfigError, match="margin"):
        DMEConfig(margin=-1.0)
    with pytest.raises(ConfigError, match="corruption"):
        AutoencoderConfig(corruption=1.0)
    config = DeepConfig(noise=NoiseConfig(5.0, 15.0), pretrain=AutoencoderConfig(epochs=2))
    assert DeepConfig.from_json(json.loads(json.dumps(config.to_json()))) == config
    dme = DMEConfig(hard_k=7)
    assert DMEConfig.from_json(json.loads(json.dumps(dme.to_json()))) == dme


@pytest.mark.parametrize("name", ["ours", "dme"])
def test_ranks_own_consensus_above_a_random_negative(name, small_split):
    """A learning sanity check: on training tasks, the task's own consensus scores above a
    random negative (DTW-MT to the consensus above t_w) most of the time."""
    train = small_split[0]
    model = _tiny(name, epochs=12, validation_fraction=0.0)
    model.fit(train)
    assert isinstance(model, PoolModel)
    data = prepare(train)
    labels = data.labels(NoiseConfig(8.0, 16.0))
    rng = np.random.default_rng(0)
    wins = []
    for t, task in enumerate(data.tasks):
        negatives = np.flatnonzero(labels[t] == 0)
        if not len(negatives):
            continue
        scores = model.score_pool(task.part.points, task.instruction)
        wins.append(scores[data.consensus[t]] > scores[rng.choice(negatives)])
    assert np.mean(wins) > 0.75


@pytest.mark.parametrize("name", ["ours", "dme"])
def test_trusted_candidates_are_positives_of_some_training_task(name, small_split):
    """``candidates="trusted"``: the pool keeps only trajectories within t_g of some
    training task's consensus (the training noise model applied at inference)."""
    train = small_split[0]
    model = _tiny(name, candidates="trusted")
    model.fit(train)
    assert isinstance(model, PoolModel)
    data = prepare(train)
    trusted = (data.labels(model.config.noise) == 1).any(axis=0)  # type: ignore[attr-defined]
    expected = [e.trajectory for e, keep in zip(data.pool, trusted, strict=True) if keep]
    assert model.pool_ == expected
    assert 0 < len(model.pool_) < len(data.pool)
    assert len(model.pool_features_) == len(model.pool_)  # type: ignore[attr-defined]


def test_ours_no_noise_ignores_the_trusted_candidate_set(small_split):
    """The ablation without noise handling has none at inference either."""
    model = _tiny("ours-no-noise", candidates="trusted").fit(small_split[0])
    assert isinstance(model, PoolModel)
    assert len(model.pool_) == len(prepare(small_split[0]).pool)


def test_ensemble_averages_members_and_round_trips(small_split, tmp_path):
    train, test = small_split
    model = _tiny("ours", ensemble=2, refit=False).fit(train)
    assert isinstance(model, PoolModel)
    assert len(model.history_["epochs"]) == 2  # type: ignore[attr-defined]
    net = model.net_  # type: ignore[attr-defined]
    task = test.tasks()[0]
    xp, xl = model.query_inputs(task.part.points, task.instruction)  # type: ignore[attr-defined]
    xt = torch.from_numpy(model.pool_features_)  # type: ignore[attr-defined]
    with torch.no_grad():
        members = [m.score_queries(xp, xl, m.pool_cache(xt))[0] for m in net.members]
    np.testing.assert_allclose(
        model.score_pool(task.part.points, task.instruction),
        torch.stack(members).mean(dim=0).double().numpy(),
        rtol=1e-5,
        atol=1e-5,
    )
    loaded = load(model.save(tmp_path / "ensemble"))
    np.testing.assert_allclose(
        loaded.rank(task.part.points, task.instruction, k=5)[0].score,
        model.rank(task.part.points, task.instruction, k=5)[0].score,
    )


def test_candidate_and_ensemble_options_are_validated():
    with pytest.raises(ConfigError, match="candidates"):
        DeepConfig(candidates="some")
    with pytest.raises(ConfigError, match="candidates"):
        DMEConfig(candidates="none")
    with pytest.raises(ConfigError, match="ensemble"):
        DeepConfig(ensemble=0)


def test_noise_thresholds_are_chosen_on_the_inner_split(small_split):
    """With a noise grid, the first member's validated fit runs once per thresholds and
    the model trains with those of least validation error; thresholds that give no
    negative pair are left out, and the default's are tried first."""
    grid = ((4.0, 8.0), (12.0, 24.0), (1.0, 1e6))  # the last: nothing is a negative
    model = _tiny("ours", noise_grid=grid).fit(small_split[0])
    history = model.history_  # type: ignore[attr-defined]
    errors = history["noise_validation"]
    assert list(errors) == ["8/16", "4/8", "12/24"]
    best = min(errors, key=errors.get)
    assert history["noise"] == [float(v) for v in best.split("/")]
    assert min(history["validation"][0]) == errors[best]
    assert "noise" not in _tiny("ours").fit(small_split[0]).history_  # type: ignore[attr-defined]


def test_a_noise_grid_is_validated_and_round_trips_json():
    with pytest.raises(ConfigError, match="negative_above"):
        DeepConfig(noise_grid=((10.0, 5.0),))
    with pytest.raises(ConfigError, match="noise_grid"):
        DeepConfig(noise_grid=((1.0,),))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="noise_grid"):
        DeepConfig(noise_grid="6/12")  # type: ignore[arg-type]
    config = DeepConfig(noise_grid=[[6, 12], [10, 20]])  # type: ignore[arg-type]
    assert config.noise_grid == ((6.0, 12.0), (10.0, 20.0))
    assert DeepConfig.from_json(json.loads(json.dumps(config.to_json()))) == config
    tried = DeepConfig(noise_grid=((8.0, 16.0), (6.0, 12.0))).noise_candidates()
    assert tried == [NoiseConfig(8.0, 16.0), NoiseConfig(6.0, 12.0)], "the default once, first"
