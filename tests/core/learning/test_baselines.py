"""What is particular to the paper's baselines: part classifier, SSVM, LSSVM +
kinematics, similarity models (the contract every model keeps is test_contract.py)."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

from robobarista_core import rotations
from robobarista_core.dataset import Dataset
from robobarista_core.dtw import consensus_index, dtw_mt_matrix
from robobarista_core.errors import ConfigError
from robobarista_core.learning import create, model_class
from robobarista_core.learning.base import TransferModel
from robobarista_core.learning.models.common.shape_features import (
    DESCRIPTOR_DIM,
    shape_descriptor,
)
from robobarista_core.learning.models.lssvm.configuration import LSSVMConfig
from robobarista_core.learning.models.lssvm.kinematics import fit_joint
from robobarista_core.learning.models.lssvm.modeling import LSSVMKinematicModel, choose_rounds
from robobarista_core.learning.models.nearest_neighbour.configuration import (
    NearestNeighbourConfig,
)
from robobarista_core.learning.models.part_classifier.modeling import PartClassifierModel
from robobarista_core.learning.models.ssvm.configuration import SSVMConfig
from robobarista_core.learning.models.ssvm.modeling import SSVMModel
from robobarista_core.learning.validation import clearly_better
from robobarista_core.trajectory import Trajectory

FITTED = ["similarity-random", "similarity-weights", "nearest-neighbour"]


def _quick(name: str) -> TransferModel:
    return create(name, model_class(name).config_class.quick())


@pytest.fixture(scope="module")
def fitted(small_split: tuple[Dataset, Dataset]) -> dict[str, TransferModel]:
    train, _ = small_split
    out = {name: _quick(name).fit(train) for name in FITTED}
    # The latent joints need the default budget of steps to be learnt (one λ and a fixed
    # number of CCCP rounds: no search, which may keep the SSVM's latent weights 0).
    out["lssvm-kinematic"] = create(
        "lssvm-kinematic", LSSVMConfig(lambdas=(0.1,), rounds=(3,))
    ).fit(train)
    return out


def test_part_classifier_beats_the_majority_class_on_held_out_objects(small_dataset):
    correct = total = majority_correct = 0
    for fold in (1, 2, 3):
        train, test = small_dataset.split(fold)
        model = _quick("part-classifier").fit(train)
        assert isinstance(model, PartClassifierModel)
        majority = Counter(t.part.label for t in train.tasks()).most_common(1)[0][0]
        for task in test.tasks():
            correct += model.predict_label(task.part.points) == task.part.label
            majority_correct += task.part.label == majority
            total += 1
    assert correct / total > majority_correct / total


def test_similarity_weights_returns_the_consensus_of_an_identical_task(fitted, small_split):
    train, _ = small_split
    tasks = [t for t in train.tasks() if t.crowd]
    counts = Counter(t.instruction for t in tasks)
    task = next(t for t in tasks if counts[t.instruction] == 1 and len(t.crowd) >= 3)
    crowd = [d.trajectory for d in task.crowd]
    consensus = crowd[consensus_index(dtw_mt_matrix(crowd))]
    assert fitted["similarity-weights"].predict(task.part.points, task.instruction) == consensus
    # similarity-random picks one of that task's demonstrations.
    pick = fitted["similarity-random"].predict(task.part.points, task.instruction)
    assert any(pick == t for t in crowd)


def test_nearest_neighbour_transfers_the_consensus_of_the_most_similar_task(fitted, small_split):
    """Language and grid cosine: a training task's own query is its nearest neighbour."""
    train, _ = small_split
    tasks = [t for t in train.tasks() if t.crowd]
    counts = Counter(t.instruction for t in tasks)
    model = fitted["nearest-neighbour"]
    for task in [t for t in tasks if counts[t.instruction] == 1][:5]:
        crowd = [d.trajectory for d in task.crowd]
        consensus = crowd[consensus_index(dtw_mt_matrix(crowd))]
        ranked = model.rank(task.part.points, task.instruction, k=len(crowd))
        assert ranked[0].trajectory == consensus
        assert {hash(c.trajectory) for c in ranked} == {hash(t) for t in crowd}


def test_nearest_neighbour_weights_choose_the_modality(small_split):
    """Language alone ranks every task with the query's words first, whatever the cloud;
    the grid alone ignores the words."""
    train, test = small_split
    language = create("nearest-neighbour", NearestNeighbourConfig(grid_weight=0.0)).fit(train)
    grid = create("nearest-neighbour", NearestNeighbourConfig(language_weight=0.0)).fit(train)
    task = test.tasks()[0]
    other = test.tasks()[1].part.points
    assert language.predict(other, task.instruction) == language.predict(
        task.part.points, task.instruction
    )
    assert grid.predict(task.part.points, "push the button") == grid.predict(
        task.part.points, "pull the lever"
    )
    with pytest.raises(ConfigError, match="cannot both be 0"):
        NearestNeighbourConfig(language_weight=0.0, grid_weight=0.0)


def test_shape_descriptor_is_finite_and_fixed_size(small_dataset):
    for task in small_dataset.tasks()[:5]:
        d = shape_descriptor(task.part.points)
        assert d.shape == (DESCRIPTOR_DIM,)
        assert np.all(np.isfinite(d))


# -- latent joints --------------------------------------------------------------------
def _arc(radius: float = 0.05, sweep_deg: float = 80.0) -> Trajectory:
    """Grasp a handle 5 cm from a vertical hinge at the origin and swing it."""
    angles = np.radians(np.linspace(0.0, sweep_deg, 9))
    hold = np.column_stack([radius * np.cos(angles), radius * np.sin(angles), np.zeros(9)])
    grip = rotations.from_axis_angle(np.array([0.0, 0.0, 1.0]), angles)
    t = np.vstack([hold[0] + [0.1, 0.0, 0.0], hold[0], hold, hold[-1], hold[-1] + [0, 0, 0.1]])
    q = np.vstack([grip[0], grip[0], grip, grip[-1], grip[-1]])
    gripper = np.array([0, 0] + [2] * 9 + [0, 0], dtype=np.int8)
    return Trajectory(gripper, t, q)


def _push() -> Trajectory:
    """Approach a button along −y and push it in 2 cm, orientation fixed."""
    y = np.array([0.12, 0.02, 0.01, 0.0, -0.01, -0.02, 0.1])
    t = np.column_stack([np.zeros(7), y, np.zeros(7)])
    q = np.tile(rotations.from_axis_angle(np.array([1.0, 0.0, 0.0]), 0.3), (7, 1))
    return Trajectory(np.ones(7, dtype=np.int8), t, q)


def test_latent_joint_of_an_arc_is_revolute_and_of_a_push_prismatic():
    arc = fit_joint(_arc())
    assert arc.type == "revolute"
    assert abs(arc.axis[2]) > 0.99
    assert np.linalg.norm(np.array(arc.centre)[:2]) < 0.005
    push = fit_joint(_push())
    assert push.type == "prismatic"
    assert abs(push.axis[1]) > 0.99
    still = Trajectory(np.ones(3, dtype=np.int8), np.zeros((3, 3)), np.tile([0, 0, 0, 1.0], (3, 1)))
    assert fit_joint(still).type == "fixed"


def test_learned_latent_joint_agrees_on_clear_cases(fitted, small_split):
    _, test = small_split
    model = fitted["lssvm-kinematic"]
    assert isinstance(model, LSSVMKinematicModel)
    points = test.tasks()[0].part.points
    turned = model.infer_joint(points, "swing the door open", _arc(sweep_deg=90.0))
    assert turned.type == "revolute"
    pushed = model.infer_joint(points, "push the button", _push())
    assert pushed.type == "prismatic"


def test_arc_fit_without_rotation_uses_the_circle():
    # Positions on an arc but the gripper orientation held fixed (a sliding grasp).
    arc = _arc()
    still = np.tile(arc.rotations[0], (len(arc), 1))
    joint = fit_joint(Trajectory(arc.gripper, arc.translations, still))
    assert joint.type == "revolute"
    assert math.isclose(abs(joint.axis[2]), 1.0, abs_tol=1e-6)


# -- the latent SSVM starts from the SSVM ---------------------------------------------
def test_lssvm_searches_the_ssvms_grid_with_the_ssvms_steps():
    ssvm, lssvm = SSVMConfig(), LSSVMConfig()
    assert (lssvm.lambdas, lssvm.iterations) == (ssvm.lambdas, ssvm.iterations)
    assert 0 in lssvm.rounds and max(lssvm.rounds) >= 1
    quick_ssvm, quick_lssvm = SSVMConfig.quick(), LSSVMConfig.quick()
    assert (quick_lssvm.lambdas, quick_lssvm.iterations) == (
        quick_ssvm.lambdas,
        quick_ssvm.iterations,
    )


def test_lssvm_rounds_are_a_grid_of_whole_numbers():
    assert LSSVMConfig(rounds=[2, 0, 2]).rounds == (0, 2)  # type: ignore[arg-type]
    # Saved before the grid: one number, exactly that many rounds.
    assert LSSVMConfig(rounds=3).rounds == (3,)  # type: ignore[arg-type]
    for bad in ((), (-1,), (1.5,), "3", (True,)):
        with pytest.raises(ConfigError, match="rounds"):
            LSSVMConfig(rounds=bad)  # type: ignore[arg-type]


def test_lssvm_without_cccp_rounds_is_the_ssvm(small_split):
    """Round 0 of CCCP is the SSVM's solution, latent weights 0: the same scores."""
    train, test = small_split
    ssvm = create("ssvm", SSVMConfig(lambdas=(0.01,), iterations=40)).fit(train)
    lssvm = create("lssvm-kinematic", LSSVMConfig(lambdas=(0.01,), iterations=40, rounds=(0,)))
    lssvm.fit(train)
    assert isinstance(ssvm, SSVMModel) and isinstance(lssvm, LSSVMKinematicModel)
    assert all(not theta.any() for theta in lssvm.theta_)
    for task in test.tasks()[:5]:
        np.testing.assert_allclose(
            lssvm.score_pool(task.part.points, task.instruction),
            ssvm.score_pool(task.part.points, task.instruction),
            rtol=0,
            atol=1e-9,
        )


def test_lssvm_inner_cv_is_never_worse_than_the_ssvms(small_split):
    """λ and the rounds are chosen together by the SSVM's inner CV, round 0 being the
    SSVM: the latent joint is kept only where it lowers the held-out DTW-MT."""
    train, _ = small_split
    lambdas = (0.01, 0.1)
    ssvm = create("ssvm", SSVMConfig(lambdas=lambdas, iterations=40)).fit(train)
    lssvm = create("lssvm-kinematic", LSSVMConfig(lambdas=lambdas, iterations=40, rounds=(0, 1)))
    lssvm.fit(train)
    assert isinstance(ssvm, SSVMModel) and isinstance(lssvm, LSSVMKinematicModel)
    chosen = lssvm.chosen_
    by_candidate = dict(zip(map(tuple, chosen["candidates"]), chosen["inner_cv_dtw"], strict=True))
    assert [by_candidate[(lam, 0)] for lam in lambdas] == pytest.approx(
        ssvm.chosen_["inner_cv_dtw"], abs=1e-9
    )
    assert min(chosen["inner_cv_dtw"]) <= min(ssvm.chosen_["inner_cv_dtw"])
    best = min(by_candidate, key=by_candidate.__getitem__)
    best_ssvm = min((c for c in by_candidate if c[1] == 0), key=by_candidate.__getitem__)
    assert (chosen["lambda"], chosen["rounds"]) in (best, best_ssvm)


def test_a_latent_round_must_beat_the_ssvm_clearly():
    """A latent model that wins the inner CV by a hair, on noisy tasks, gives way to the
    best SSVM; one that wins on every task is kept."""
    candidates = [(0.01, 0), (0.01, 1), (0.1, 0), (0.1, 1)]
    ssvm = np.array([5.0, 6.0, 7.0, 8.0, 9.0, 10.0])
    worse_ssvm = ssvm + 1.0
    noisy = ssvm + np.array([-2.0, 2.0, -2.0, 2.0, -2.0, 1.4])  # 0.1 lower on average
    steady = ssvm - 0.5
    per_task = np.stack([worse_ssvm, noisy, ssvm, worse_ssvm])
    assert per_task.mean(axis=1).argmin() == 1, "the latent model wins on the mean"
    assert choose_rounds(candidates, per_task) == (0.1, 0)
    assert choose_rounds(candidates, np.stack([worse_ssvm, steady, ssvm, noisy])) == (0.01, 1)
    assert choose_rounds(candidates, np.stack([ssvm, noisy + 5, worse_ssvm, steady + 5])) == (
        0.01,
        0,
    )
    assert choose_rounds(candidates, None) == (0.01, 0), "no inner CV: the first, an SSVM"
    assert not clearly_better(ssvm, ssvm).any()
    assert not clearly_better(ssvm[:1] - 1, ssvm[:1]).any(), "one task says nothing"


def test_clearly_better_corrects_for_the_number_of_candidates_tried():
    """An improvement of about two standard errors is clear for one candidate tried, but
    not as the best of nine, eight of which are noise: the best of nine noisy means is
    that low by chance often enough (the winner's curse of a grid search)."""
    rng = np.random.default_rng(3)
    than = rng.normal(10.0, 2.0, size=200)
    noise = rng.normal(0.0, 1.0, size=200)
    modest = than + (noise - noise.mean()) / noise.std(ddof=1) - 2.1 / np.sqrt(200)
    others = than + rng.normal(0.0, 1.0, size=(8, 200))
    assert clearly_better(modest, than).tolist() == [True]
    assert not clearly_better(np.vstack([modest, others]), than).any()
    assert clearly_better(np.vstack([modest - 0.3, others]), than).tolist() == [True] + [False] * 8
    assert not clearly_better(than + 0.5, than).any(), "worse is never clearly better"
