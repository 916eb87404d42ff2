"""``robobarista train``, ``predict`` and ``evaluate`` end to end, on a small dataset."""

import json
import shutil

import numpy as np
import pytest

from robobarista_core.cli import main
from robobarista_core.dataset import read_dataset, write_dataset
from robobarista_core.dataset.format import format_point_cloud
from robobarista_core.part_frame import part_frame_from_points
from robobarista_core.pointcloud_io import CloudFormat, write_cloud
from robobarista_core.synth import SynthConfig, generate
from robobarista_core.trajectory_format import parse_trajectory


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli") / "dataset"
    write_dataset(generate(SynthConfig(objects=10, seed=8)), folder)
    return folder


@pytest.fixture(scope="module")
def model_dir(dataset_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "chance-model"
    assert main(["train", str(dataset_dir), "--model", "chance", "--out", str(out)]) == 0
    return out


def test_train_saves_a_model_folder(model_dir, capsys):
    assert (model_dir / "model.json").is_file()
    assert json.loads((model_dir / "model.json").read_text())["model"] == "chance"


def test_predict_prints_a_training_trajectory(dataset_dir, model_dir, tmp_path, capsys):
    dataset = read_dataset(dataset_dir)
    task = dataset.tasks()[0]
    cloud = tmp_path / "part.txt"
    cloud.write_text(format_point_cloud(task.part.points))
    capsys.readouterr()
    assert (
        main(
            [
                "predict",
                str(model_dir),
                "--point-cloud",
                str(cloud),
                "--instruction",
                task.instruction,
            ]
        )
        == 0
    )
    trajectory = parse_trajectory(capsys.readouterr().out)
    pool = [d.trajectory for d in dataset.demonstrations("crowd")]
    assert trajectory in pool


def test_predict_world_frame_returns_the_trajectory_in_the_world(
    dataset_dir, model_dir, tmp_path, capsys
):
    dataset = read_dataset(dataset_dir)
    task = dataset.tasks()[1]
    world = task.part.points.xyz @ np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]]).T + [
        0.2,
        1.0,
        0.7,
    ]
    cloud = tmp_path / "world.txt"
    cloud.write_text("\n".join(",".join(f"{v:.6f}" for v in p) for p in world) + "\n")
    args = [
        "predict",
        str(model_dir),
        "--point-cloud",
        str(cloud),
        "--instruction",
        task.instruction,
    ]
    capsys.readouterr()
    assert main([*args, "--world-frame"]) == 0
    in_world = parse_trajectory(capsys.readouterr().out)
    frame = part_frame_from_points(np.loadtxt(cloud, delimiter=","))
    in_part = frame.trajectory_to_part(in_world)
    pool = [d.trajectory for d in dataset.demonstrations("crowd")]
    assert any(in_part.allclose(p, atol=1e-6) for p in pool)


@pytest.mark.parametrize(
    ("suffix", "fmt"),
    [(".pcd", CloudFormat.PCD_BINARY_COMPRESSED), (".ply", CloudFormat.PLY_ASCII)],
)
def test_predict_reads_ply_and_pcd_like_the_text_format(
    dataset_dir, model_dir, tmp_path, capsys, suffix, fmt
):
    dataset = read_dataset(dataset_dir)
    task = dataset.tasks()[2]
    points = task.part.points
    text = tmp_path / "part.txt"
    text.write_text(format_point_cloud(points))
    scan = tmp_path / f"part{suffix}"
    with_gap = np.vstack([points.xyz, [[np.nan] * 3]])  # an invalid point is dropped
    colours = None if points.rgb is None else np.vstack([points.rgb, [[0, 0, 0]]])
    write_cloud(scan, with_gap, colours, format=fmt, precision="float64")
    outputs = []
    for path in (text, scan):
        capsys.readouterr()
        args = ["predict", str(model_dir), "--point-cloud", str(path)]
        assert main([*args, "--instruction", task.instruction]) == 0
        outputs.append(capsys.readouterr().out)
    assert outputs[0] == outputs[1]
    scan.write_bytes(scan.read_bytes()[:-3])
    args = ["predict", str(model_dir), "--point-cloud", str(scan), "--instruction", "x"]
    assert main(args) == 2
    assert f"part{suffix}" in capsys.readouterr().err


def test_evaluate_writes_results_table_and_plots(dataset_dir, tmp_path, capsys):
    out = tmp_path / "evaluation"
    assert (
        main(["evaluate", str(dataset_dir), "--models", "chance", "--out", str(out), "--jobs", "1"])
        == 0
    )
    table = capsys.readouterr().out
    assert table.startswith("| Model | per manual DTW-MT | per instruction DTW-MT |")
    results = json.loads((out / "results.json").read_text())
    assert results["ground_truth"] == "expert"
    assert set(results["models"]) == {"chance"}
    for name in ("results.md", "accuracy_curves.png", "fold_accuracy.png"):
        assert (out / name).is_file()
    assert not (out / "checkpoint").exists()  # kept only while a run can still resume


def test_evaluate_trains_a_model_with_the_configuration_given(dataset_dir, tmp_path, capsys):
    """--config NAME=FILE replaces the model's defaults by FILE's options (the others
    keep theirs), and results.json says which were used."""
    options = tmp_path / "chance.json"
    options.write_text('{"seed": 7}')
    runs = {}
    for label, extra in (("default", []), ("seed7", ["--config", f"chance={options}"])):
        out = tmp_path / label
        args = ["evaluate", str(dataset_dir), "--models", "chance", "--out", str(out), *extra]
        assert main([*args, "--jobs", "1"]) == 0
        runs[label] = json.loads((out / "results.json").read_text())
    used = runs["seed7"]["params"]["models"]["chance"]
    assert used["seed"] == 7
    assert used["features"] == runs["default"]["params"]["models"]["chance"]["features"]
    assert runs["default"]["params"]["models"]["chance"]["seed"] == 0
    folds = [runs[k]["models"]["chance"]["folds"] for k in ("default", "seed7")]
    assert [f["per_instruction_dtw"] for f in folds[0]] != [
        f["per_instruction_dtw"] for f in folds[1]
    ]


def test_evaluate_chooses_among_a_grid_on_each_fold(dataset_dir, tmp_path):
    """--grid NAME=FILE: each fold is fitted with the configuration that nested
    cross-validation on its training objects chooses; results.json shows the grid and
    each fold's choice with the candidates' inner accuracy and DTW-MT."""
    grid = tmp_path / "grid.json"
    grid.write_text('[{"seed": 1}, {"seed": 2}]')
    out = tmp_path / "nested"
    args = ["evaluate", str(dataset_dir), "--models", "chance", "--grid", f"chance={grid}"]
    assert main([*args, "--out", str(out), "--jobs", "1"]) == 0
    results = json.loads((out / "results.json").read_text())
    assert [c["seed"] for c in results["params"]["models"]["chance"]["grid"]] == [1, 2]
    for fold in results["models"]["chance"]["folds"]:
        chosen = fold["chosen"]
        assert len(chosen["inner_dtw"]) == len(chosen["inner_accuracy"]) == 2
        best = max(range(2), key=lambda k: (chosen["inner_accuracy"][k], -chosen["inner_dtw"][k]))
        assert chosen["index"] == best


def test_report_redraws_an_evaluation_folder_without_training(dataset_dir, tmp_path, capsys):
    out = tmp_path / "evaluation"
    models = "chance,similarity-random,similarity-weights"
    assert main(["evaluate", str(dataset_dir), "--models", models, "--out", str(out)]) == 0
    table = (out / "results.md").read_text()
    assert "resamples of the test tasks" in table
    (out / "results.md").unlink()
    (out / "ranking_agreement.png").unlink()
    capsys.readouterr()
    assert main(["report", str(out)]) == 0
    assert capsys.readouterr().out == table
    assert (out / "results.md").read_text() == table
    assert (out / "ranking_agreement.png").is_file()


def test_report_sets_draws_side_by_side(dataset_dir, tmp_path, capsys):
    first = tmp_path / "seed0"
    models = "chance,similarity-random,similarity-weights"
    assert main(["evaluate", str(dataset_dir), "--models", models, "--out", str(first)]) == 0
    second = tmp_path / "seed1"
    shutil.copytree(first, second)
    capsys.readouterr()
    assert main(["report", str(first), str(second)]) == 2
    assert "--draws OUT" in capsys.readouterr().err
    assert main(["report", str(first), "--draws", str(tmp_path / "d")]) == 2
    assert "two or more" in capsys.readouterr().err
    assert main(["report", str(first), str(second), "--draws", str(tmp_path / "d")]) == 0
    table = capsys.readouterr().out
    assert table.startswith("| model | real crowd data | seed0 | seed1 | mean ± std over draws |")
    assert (tmp_path / "d" / "draws.md").read_text() == table
    assert (tmp_path / "d" / "draws_accuracy.png").is_file()


def test_report_says_what_is_missing(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "no results here" in capsys.readouterr().err
    (tmp_path / "results.json").write_text('{"models": {}}')
    assert main(["report", str(tmp_path)]) == 2
    assert "not a results.json of `robobarista evaluate`" in capsys.readouterr().err
    (tmp_path / "results.json").write_text(
        '{"ground_truth": "consensus", "params": {}, "models": {}}'
    )
    (tmp_path / "tasks.json").write_text("{")
    assert main(["report", str(tmp_path)]) == 2
    assert "tasks.json" in capsys.readouterr().err


def test_report_reads_an_evaluation_from_before_per_task_results(dataset_dir, tmp_path, capsys):
    """Folders written before tasks.json existed are reported, without the bootstrap."""
    out = tmp_path / "old"
    models = "chance,similarity-random,similarity-weights"
    assert main(["evaluate", str(dataset_dir), "--models", models, "--out", str(out)]) == 0
    (out / "tasks.json").unlink()
    results = json.loads((out / "results.json").read_text())
    del results["ranking_agreement"]  # not written then either
    (out / "results.json").write_text(json.dumps(results))
    capsys.readouterr()
    assert main(["report", str(out)]) == 0
    table = capsys.readouterr().out
    assert "Ranking agreement with the real crowd data" in table
    assert "resamples of the test tasks" not in table
    shutil.copytree(out, tmp_path / "other")
    assert main(["report", str(out), str(tmp_path / "other"), "--draws", str(tmp_path / "d")]) == 0
    rows = capsys.readouterr().out.splitlines()
    assert rows[-3].startswith("| ρ with the real crowd data |")  # no bootstrap row
    assert rows[-2] == "| ρ with the other draws (median) | | 1.00 | 1.00 | 1.00 over 1 pair |"
    assert rows[-1] == "| ρ with the other draws' mean | | 1.00 | 1.00 | 1.00 over 2 draws |"


def _with_config(spec: str, message: str, flag: str = "--config") -> tuple[list[str], str]:
    """``evaluate`` of ``chance`` with ``--config SPEC`` (or ``flag``), and the error it
    must print."""
    return (["evaluate", "{data}", "--models", "chance", flag, spec, "--out", "{tmp}/e"], message)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["train", "{data}", "--model", "espresso", "--out", "{tmp}/m"], "unknown model"),
        (
            ["predict", "{tmp}/none", "--point-cloud", "{good}", "--instruction", "x"],
            "not a saved model",
        ),
        (
            ["predict", "{model}", "--point-cloud", "{tmp}/missing.txt", "--instruction", "x"],
            "no such file",
        ),
        (
            ["predict", "{model}", "--point-cloud", "{bad}", "--instruction", "x"],
            "bad.txt:2: expected comma-separated numbers",
        ),
        (
            ["predict", "{model}", "--point-cloud", "{good}", "--instruction", "  "],
            "instruction is empty",
        ),
        (["evaluate", "{data}", "--models", "chance,nope", "--out", "{tmp}/e"], "unknown model"),
        _with_config("chance", "--config takes NAME=FILE"),
        _with_config("ssvm={options}", "--config ssvm: not among the models evaluated (chance)"),
        _with_config("chance={bad}", "bad.txt is not JSON"),
        _with_config(
            "chance={options}", "--config chance: ChanceConfig has no option(s) ['espresso']"
        ),
        _with_config("chance={tmp}/missing.json", "no such file"),
        _with_config("chance", "--grid takes NAME=FILE", "--grid"),
        _with_config("chance={options}", "must hold a JSON list of two or more", "--grid"),
        _with_config("chance={one}", "must hold a JSON list of two or more", "--grid"),
        _with_config("chance={bad}", "bad.txt is not JSON", "--grid"),
        _with_config(
            "chance={bad_grid}",
            "--grid chance: ChanceConfig has no option(s) ['espresso']",
            "--grid",
        ),
        _with_config("ssvm={grid}", "--grid ssvm: not among the models evaluated", "--grid"),
        (
            [
                *_with_config("chance={seed}", "")[0],
                *["--grid", "chance={grid}"],
            ],
            "--grid chance: the model has a --config too",
        ),
    ],
)
def test_learning_commands_report_bad_input_with_exit_2(
    args, message, dataset_dir, model_dir, tmp_path, capsys
):
    bad = tmp_path / "bad.txt"
    bad.write_text("0.1,0.2,0.3\n0.1,zero,0.3\n")
    good = tmp_path / "good.txt"
    good.write_text("0.1,0.2,0.3\n")
    files = {
        "options": '{"espresso": 1}',
        "seed": '{"seed": 7}',
        "grid": '[{"seed": 1}, {"seed": 2}]',
        "one": '[{"seed": 1}]',
        "bad_grid": '[{"seed": 1}, {"espresso": 1}]',
    }
    for name, text in files.items():
        (tmp_path / f"{name}.json").write_text(text)
    paths = {name: tmp_path / f"{name}.json" for name in files}
    filled = [
        a.format(data=dataset_dir, tmp=tmp_path, model=model_dir, bad=bad, good=good, **paths)
        for a in args
    ]
    assert main(filled) == 2
    captured = capsys.readouterr()
    assert message in captured.err
    assert captured.out == ""
    assert not (tmp_path / "e").exists(), "nothing written for a command refused"
