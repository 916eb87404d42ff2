"""The ``robobarista`` command line.

Each sub-command is a small function from parsed arguments to an exit code; the
commands that make and describe datasets live in :mod:`robobarista_core.cli_dataset`.
Results go to stdout; progress bars and errors go to stderr. A domain error
(bad file, bad value) prints ``robobarista: error: ...`` and exits with 2.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any, NoReturn

from robobarista_core.cli_dataset import register as register_dataset_commands
from robobarista_core.config import GROUND_TRUTH_CHOICES, DTWConfig
from robobarista_core.errors import ConfigError, RobobaristaError

Handler = Callable[[argparse.Namespace], int]

#: Entry-point group of packages that add commands (the server adds ``serve``,
#: ``db``, ``invite``, ``openapi``): each entry is ``register(subparsers)``, adding
#: parsers whose ``handler`` default runs them. The core never imports them.
COMMANDS_GROUP = "robobarista.commands"
#: What to install for the platform's commands when only the library is installed.
PLATFORM_EXTRA = "robobarista[server]"

#: The options of ``compare-trajectories``: flag, DTWConfig field, meaning.
DTW_OPTIONS = (
    ("--alpha-t", "alpha_t_m", "α_T in metres"),
    ("--alpha-r", "alpha_r_deg", "α_R in degrees"),
    ("--beta", "beta", "β, the gripper-mismatch factor"),
    ("--gamma", "gamma", "γ of the weights exp(−γ‖t‖)"),
)


def _cmd_compare_trajectories(args: argparse.Namespace) -> int:
    from robobarista_core.dtw import dtw_mt
    from robobarista_core.trajectory_format import read_trajectory

    config = DTWConfig(**{field: getattr(args, field) for _flag, field, _help in DTW_OPTIONS})
    value = dtw_mt(read_trajectory(args.a), read_trajectory(args.b), config)
    print(f"{value:.6f}")
    return 0


def _read_query_points(path: Path) -> Any:
    """A point cloud file: the dataset's ``x,y,z[,r,g,b]`` text, or PLY / PCD (any encoding
    :func:`robobarista_core.pointcloud_io.read_cloud` reads; invalid points dropped)."""
    from robobarista_core.dataset import PointCloud
    from robobarista_core.dataset.format import read_point_cloud

    if path.suffix.lower() not in (".ply", ".pcd"):
        return read_point_cloud(path)
    from robobarista_core.pointcloud_io import read_cloud

    if not path.is_file():
        raise FileNotFoundError(2, "no such file", str(path))
    cloud = read_cloud(path)
    return PointCloud.make(cloud.points, cloud.colours)


def _cmd_train(args: argparse.Namespace) -> int:
    from robobarista_core.dataset import read_dataset
    from robobarista_core.learning import create

    dataset = read_dataset(args.dataset)
    model = create(args.model)
    model.fit(dataset)
    model.save(args.out)
    print(json.dumps({"model": args.model, "out": str(args.out), **dataset.summary()}))
    return 0


def _cmd_predict(args: argparse.Namespace) -> int:
    from robobarista_core.dataset import PointCloud
    from robobarista_core.learning import load
    from robobarista_core.part_frame import part_frame_from_points
    from robobarista_core.trajectory_format import format_trajectory

    if (args.model_dir is None) == (args.server is None):
        raise RobobaristaError("give a MODEL_DIR, or --server URL (and --api-key), not both")
    points = _read_query_points(args.point_cloud)
    if not args.instruction.strip():
        raise RobobaristaError("the instruction is empty")
    if args.server is not None:
        trajectory = _predict_remote(args, points)
    elif args.world_frame:
        model = load(args.model_dir)
        frame = part_frame_from_points(points.xyz)
        local = PointCloud.make(frame.points_to_part(points.xyz), points.rgb)
        trajectory = frame.trajectory_to_world(model.predict(local, args.instruction))
    else:
        trajectory = load(args.model_dir).predict(points, args.instruction)
    sys.stdout.write(format_trajectory(trajectory))
    return 0


def _predict_remote(args: argparse.Namespace, points: Any) -> Any:
    """The best trajectory from a server's ``POST /api/v1/predict`` (stdlib HTTP: the core
    never imports the server)."""
    import urllib.error
    import urllib.request

    import numpy as np

    from robobarista_core.trajectory import GripperState, Trajectory

    if not args.api_key:
        raise RobobaristaError("--server needs --api-key KEY (or ROBOBARISTA_API_KEY)")
    rows = points.xyz if points.rgb is None else np.hstack([points.xyz, points.rgb])
    body = {
        "points": rows.tolist(),
        "instruction": args.instruction,
        "frame": "world" if args.world_frame else "part",
    }
    request = urllib.request.Request(
        args.server.rstrip("/") + "/api/v1/predict",
        data=json.dumps(body).encode(),
        headers={"Content-Type": "application/json", "X-API-Key": args.api_key},
        method="POST",
    )
    try:
        with urllib.request.urlopen(request, timeout=args.timeout) as response:
            answer = json.loads(response.read())
    except urllib.error.HTTPError as error:
        detail = error.read().decode(errors="replace")[:500]
        raise RobobaristaError(f"the server answered {error.code}: {detail}") from None
    except (urllib.error.URLError, OSError) as error:
        raise RobobaristaError(f"cannot reach {args.server}: {error}") from None
    best = answer["trajectories"][0]
    waypoints = best["waypoints"]
    print(
        f"model version {answer['model_version']} ({answer['model']}), score "
        f"{best['score']:.4g}, from demonstration {best['source']['uuid']}",
        file=sys.stderr,
    )
    return Trajectory(
        np.array([GripperState[w["gripper"].upper()] for w in waypoints]),
        np.array([w["translation"] for w in waypoints], dtype=np.float64),
        np.array([w["rotation"] for w in waypoints], dtype=np.float64),
    )


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from robobarista_core.dataset import read_dataset
    from robobarista_core.learning import model_names
    from robobarista_core.learning.evaluation import cross_validate
    from robobarista_core.learning.report import markdown_table, write_report

    names = [n.strip() for n in args.models.split(",") if n.strip()] if args.models else None
    configs = _model_configs(args.config, names or model_names())
    grids = _model_grids(args.grid, names or model_names(), configs)
    dataset = read_dataset(args.dataset)
    result = cross_validate(
        dataset,
        names or model_names(),
        model_configs=configs,
        model_grids=grids,
        jobs=args.jobs,
        progress=True,
        n_folds=args.folds,
        truth=args.ground_truth,
        checkpoint=args.out / "checkpoint",
    )
    written = write_report(result, args.out)  # kept should the simulation fail
    extras = _evaluate_extras(args, dataset, result)
    if args.simulate:  # again, with the success rates
        written = write_report(result, args.out)
    written += extras
    shutil.rmtree(args.out / "checkpoint", ignore_errors=True)  # done: nothing to resume
    sys.stdout.write(markdown_table(result))
    for path in written:
        print(f"wrote {path}", file=sys.stderr)
    return 0


def _model_configs(specs: Sequence[str], names: Sequence[str]) -> dict[str, Any]:
    """``NAME=FILE`` pairs: the configurations that replace these models' defaults, each
    a JSON object of the options that change (as a saved model's ``model.json`` holds
    its configuration); options left out keep their defaults."""
    from robobarista_core.learning import model_class

    configs: dict[str, Any] = {}
    for name, file, options in _option_files("--config", specs, names):
        if not isinstance(options, dict):
            raise RobobaristaError(f"--config {name}: {file} must hold a JSON object of options")
        try:
            configs[name] = model_class(name).config_class.from_json(options)
        except ConfigError as error:
            raise ConfigError(f"--config {name}: {error}") from None
    return configs


def _model_grids(
    specs: Sequence[str], names: Sequence[str], configs: Mapping[str, Any]
) -> dict[str, list[Any]]:
    """``NAME=FILE`` pairs: the candidate configurations of these models, each FILE a
    JSON list of two or more objects of options that change (as for ``--config``),
    chosen on each fold by nested cross-validation."""
    from robobarista_core.learning import model_class

    grids: dict[str, list[Any]] = {}
    for name, file, grid in _option_files("--grid", specs, names):
        if name in configs:
            raise RobobaristaError(f"--grid {name}: the model has a --config too; give one")
        if not (
            isinstance(grid, list) and len(grid) >= 2 and all(isinstance(o, dict) for o in grid)
        ):
            raise RobobaristaError(
                f"--grid {name}: {file} must hold a JSON list of two or more objects of options"
            )
        try:
            grids[name] = [model_class(name).config_class.from_json(o) for o in grid]
        except ConfigError as error:
            raise ConfigError(f"--grid {name}: {error}") from None
    return grids


def _option_files(
    flag: str, specs: Sequence[str], names: Sequence[str]
) -> Iterator[tuple[str, str, Any]]:
    """(model name, file, its JSON) of each ``NAME=FILE`` of ``flag``, checked: the
    spec's shape, a model evaluated and given once, a readable JSON file."""
    seen: set[str] = set()
    for spec in specs:
        name, equals, file = spec.partition("=")
        if not equals or not name or not file:
            raise RobobaristaError(f"{flag} takes NAME=FILE (a JSON file), got {spec!r}")
        if name not in names:
            raise RobobaristaError(
                f"{flag} {name}: not among the models evaluated ({', '.join(names)})"
            )
        if name in seen:
            raise RobobaristaError(f"{flag} {name}: given twice")
        seen.add(name)
        try:
            options = json.loads(Path(file).read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as error:
            raise RobobaristaError(f"{flag} {name}: {file} is not JSON ({error})") from None
        yield name, file, options


def _evaluate_extras(args: argparse.Namespace, dataset: Any, result: Any) -> list[Path]:
    """``tasks.json`` (every test task's result) and, with ``--simulate``, the simulated
    success of every transfer and its plot."""
    from robobarista_core.learning.task_results import task_records, write_task_results

    if not args.simulate:
        return [write_task_results(task_records(result), args.out)]
    from robobarista_core.sim import simulate_results, write_simulation_report

    records = simulate_results(result, dataset, progress=True)
    threshold = float(result.params.get("accuracy_threshold", 10.0))
    return [
        write_task_results(records, args.out),
        write_simulation_report(records, args.out, threshold),
    ]


def _cmd_report(args: argparse.Namespace) -> int:
    from robobarista_core.learning.report import (
        draws_table,
        markdown_table,
        read_evaluation,
        write_draws_report,
        write_report,
    )

    if args.draws is None and len(args.folders) > 1:
        raise RobobaristaError("several folders are set side by side into --draws OUT: give it")
    if args.draws is not None and len(args.folders) < 2:
        raise RobobaristaError("--draws sets several evaluations side by side: give two or more")
    results = {folder.name: read_evaluation(folder) for folder in args.folders}
    if len(results) < len(args.folders):
        raise RobobaristaError("the folders must have distinct names (they label the draws)")
    written = []
    for folder, result in zip(args.folders, results.values(), strict=True):
        written += write_report(result, folder)
    if args.draws is None:
        sys.stdout.write(markdown_table(next(iter(results.values()))))
    else:
        written += write_draws_report(results, args.draws)
        sys.stdout.write(draws_table(results))
    for path in written:
        print(f"wrote {path}", file=sys.stderr)
    return 0


def _cmd_analyse(args: argparse.Namespace) -> int:
    from robobarista_core.learning.failures import analyse_folder

    text, written = analyse_folder(args.evaluation, args.dataset, progress=True)
    sys.stdout.write(text)
    for path in written:
        print(f"wrote {path}", file=sys.stderr)
    return 0


#: Exit status of ``simulate`` when the execution ran but its video could not be made.
EXIT_NO_VIDEO = 3


def _cmd_simulate(args: argparse.Namespace) -> int:
    if args.video is not None:
        from robobarista_core.sim.video import use_offscreen_rendering

        use_offscreen_rendering()
    from robobarista_core.dataset.format import read_object
    from robobarista_core.sim import ApplianceSimulator, SimulationError
    from robobarista_core.trajectory_format import read_trajectory

    trajectory = read_trajectory(args.trajectory)
    folder = Path(args.dataset) / args.object
    if not folder.is_dir():
        raise RobobaristaError(f"{args.dataset} has no object {args.object!r} (no folder {folder})")
    obj = read_object(folder)
    if args.part not in obj.parts:
        raise RobobaristaError(
            f"{args.object} has no part {args.part!r}; its parts: {', '.join(obj.parts)}"
        )
    tasks = [key for key, step in obj.tasks() if step.part_id == args.part]
    if not tasks:
        raise SimulationError(f"no instruction of {args.object} uses {args.part}")
    if not 0 <= args.instruction_index < len(tasks):
        raise RobobaristaError(
            f"--instruction-index {args.instruction_index} is out of range: {args.part} has "
            f"{len(tasks)} instruction(s), 0..{len(tasks) - 1}"
        )
    task = tasks[args.instruction_index]
    simulator = ApplianceSimulator(obj)
    result = simulator.execute(trajectory, task, record=args.video is not None)
    step = obj.manual(task.manual_id).steps[task.step]
    print(json.dumps({"task": str(task), "instruction": step.instruction, **result.to_json()}))
    if args.video is not None:
        from robobarista_core.sim import VideoUnavailableError, render_video

        try:
            path = render_video(simulator, result, args.video, args.part)
        except VideoUnavailableError as error:
            print(f"robobarista: no video: {error}", file=sys.stderr)
            return EXIT_NO_VIDEO
        print(f"wrote {path}", file=sys.stderr)
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    import time

    from robobarista_core.viewer import serve

    server, app = serve(
        args.dataset,
        model_dir=args.model,
        results_dir=args.results,
        host=args.host,
        port=args.port,
    )
    print(f"Robobarista viewer at http://{args.host}:{server.get_port()}", flush=True)
    try:
        while True:
            app.tick()
            time.sleep(1 / 30)
    except KeyboardInterrupt:
        server.stop()
    return 0


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors repeat the epilog (which says what commands a
    missing extra would add), so that ``robobarista serve`` without the platform says
    what to install."""

    def error(self, message: str) -> NoReturn:
        if self.epilog and "invalid choice" in message:
            message = f"{message}\n{self.epilog}"
        super().error(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="robobarista",
        description="Robobarista: crowd-sourced manipulation demonstrations and trajectory "
        "transfer.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    compare = sub.add_parser("compare-trajectories", help="print the DTW-MT of two trajectories")
    compare.add_argument("a", type=Path, help="trajectory file (Robobarista text format)")
    compare.add_argument("b", type=Path, help="trajectory file (Robobarista text format)")
    published = DTWConfig()
    for flag, field, meaning in DTW_OPTIONS:
        compare.add_argument(
            flag,
            dest=field,
            type=float,
            default=getattr(published, field),
            help=f"{meaning} (default: %(default)s)",
        )
    compare.set_defaults(handler=_cmd_compare_trajectories)

    register_dataset_commands(sub)

    train = sub.add_parser("train", help="fit a transfer model on a dataset and save it")
    train.add_argument("dataset", type=Path, help="a Robobarista-format dataset folder")
    train.add_argument("--model", required=True, help="registry name, e.g. ours, dme, chance")
    train.add_argument("--out", type=Path, required=True, help="folder to save the model in")
    train.set_defaults(handler=_cmd_train)

    predict = sub.add_parser(
        "predict", help="print the trajectory for a part and an instruction (text format)"
    )
    predict.add_argument(
        "model_dir",
        type=Path,
        nargs="?",
        help="a folder written by `robobarista train` (or ask a server: --server)",
    )
    predict.add_argument(
        "--point-cloud",
        type=Path,
        required=True,
        help="the part's points: x,y,z[,r,g,b] lines, or a .ply / .pcd file",
    )
    predict.add_argument("--instruction", required=True, help='e.g. "Pull the lever down"')
    predict.add_argument(
        "--world-frame",
        action="store_true",
        help="the points are in the world frame (z up, sensor at the origin); the trajectory "
        "comes back in it",
    )
    predict.add_argument(
        "--server", help="ask the prediction API of a server at this URL instead of a model folder"
    )
    predict.add_argument(
        "--api-key",
        default=os.environ.get("ROBOBARISTA_API_KEY"),
        help="the robot's API key for --server (default: $ROBOBARISTA_API_KEY)",
    )
    predict.add_argument(
        "--timeout", type=float, default=30.0, help="seconds to wait for the server"
    )
    predict.set_defaults(handler=_cmd_predict)

    evaluate = sub.add_parser(
        "evaluate", help="5-fold cross-validation by object: results.json, table and plots"
    )
    evaluate.add_argument("dataset", type=Path, help="a Robobarista-format dataset folder")
    evaluate.add_argument(
        "--models", default="", help="comma-separated registry names (default: all)"
    )
    evaluate.add_argument(
        "--out",
        type=Path,
        default=Path("evaluation"),
        help="folder for results.json, results.md and plots; while it runs, OUT/checkpoint "
        "keeps each finished model-fold, so that the same command run again after a stop "
        "goes on from there",
    )
    evaluate.add_argument(
        "--jobs", type=int, default=None, help="folds run in parallel (default: one per core)"
    )
    evaluate.add_argument(
        "--folds", type=int, default=5, help="folds by object when the dataset has no folds.json"
    )
    evaluate.add_argument(
        "--ground-truth",
        choices=GROUND_TRUTH_CHOICES,
        default="auto",
        help="the expert demonstration where one exists (auto), or always the test task's "
        "crowd consensus, as on real crowd data without experts (default: %(default)s)",
    )
    evaluate.add_argument(
        "--config",
        action="append",
        default=[],
        metavar="NAME=FILE",
        help="train model NAME with the options of the JSON object in FILE instead of its "
        'defaults, e.g. {"noise_grid": [[6, 12], [10, 20]]} for ours (repeatable; the '
        "options used are in results.json)",
    )
    evaluate.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=FILE",
        help="nested cross-validation: on each fold, train model NAME with whichever of the "
        "configurations in FILE (a JSON list of objects of options) transfers best in a "
        "3-fold cross-validation by object of the fold's training objects alone "
        "(repeatable; each fold's choice is in results.json)",
    )
    evaluate.add_argument(
        "--simulate",
        action="store_true",
        help="also execute every transfer in MuJoCo: success rates and success_vs_dtw.png",
    )
    evaluate.set_defaults(handler=_cmd_evaluate)

    report = sub.add_parser(
        "report",
        help="redraw evaluation folders' tables, plots and ranking bootstraps from their "
        "results.json and tasks.json, without training again; with --draws, set several "
        "side by side",
    )
    report.add_argument(
        "folders", type=Path, nargs="+", help="--out folders of `robobarista evaluate`"
    )
    report.add_argument(
        "--draws",
        type=Path,
        default=None,
        help="with several folders (evaluations of several draws of a generator): write "
        "OUT/draws.md and OUT/draws_accuracy.png, each model's accuracy per draw, its mean "
        "and spread, and each draw's ranking agreement and the mean's",
    )
    report.set_defaults(handler=_cmd_report)

    analyse = sub.add_parser(
        "analyse",
        help="where the models of an evaluation fail, task by task: analysis.md and "
        "analysis.png in the evaluation folder",
    )
    analyse.add_argument(
        "evaluation",
        type=Path,
        help="an --out folder of `robobarista evaluate` (results.json, tasks.json)",
    )
    analyse.add_argument("dataset", type=Path, help="the dataset folder it evaluated")
    analyse.set_defaults(handler=_cmd_analyse)

    simulate = sub.add_parser(
        "simulate",
        help="execute a trajectory on an object's part in MuJoCo and say whether it operates it",
    )
    simulate.add_argument("dataset", type=Path, help="a Robobarista-format dataset folder")
    simulate.add_argument(
        "trajectory", type=Path, help="trajectory file (text format, in the part frame)"
    )
    simulate.add_argument("--object", required=True, help="object id, e.g. obj001")
    simulate.add_argument("--part", required=True, help="part id, e.g. part_1")
    simulate.add_argument(
        "--instruction-index",
        type=int,
        default=0,
        help="which of the part's instructions (0-based, in manual order; default 0)",
    )
    simulate.add_argument(
        "--video",
        type=Path,
        default=None,
        help=f"also write an MP4 of the execution (offscreen EGL/OSMesa; exit {EXIT_NO_VIDEO} "
        "when this machine cannot render)",
    )
    simulate.set_defaults(handler=_cmd_simulate)

    view = sub.add_parser(
        "view", help="a viser viewer of the tasks, demonstrations, transfers and simulations"
    )
    view.add_argument("dataset", type=Path, help="a Robobarista-format dataset folder")
    view.add_argument("--model", type=Path, default=None, help="a model folder: its top transfers")
    view.add_argument(
        "--results", type=Path, default=None, help="an `evaluate --out` folder: per-task results"
    )
    view.add_argument(
        "--host", default="127.0.0.1", help="address to serve on (default: %(default)s)"
    )
    view.add_argument("--port", type=int, default=8080, help="port (default: %(default)s)")
    view.set_defaults(handler=_cmd_view)
    missing = []
    for plugin in entry_points(group=COMMANDS_GROUP):
        try:
            register = plugin.load()
        except ModuleNotFoundError as error:  # installed without its extra
            missing.append(f"{plugin.name} (needs {error.name})")
            continue
        register(sub)
    if missing:
        parser.epilog = (
            f"Commands not available: {', '.join(missing)}. The platform's commands (serve, "
            f"db, admin, invite, openapi) come with: pip install '{PLATFORM_EXTRA}'"
        )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    handler: Handler = args.handler
    try:
        return handler(args)
    except RobobaristaError as error:
        print(f"robobarista: error: {error}", file=sys.stderr)
        return 2
    except FileNotFoundError as error:
        print(f"robobarista: error: no such file: {error.filename}", file=sys.stderr)
        return 2
    except IsADirectoryError as error:
        print(
            f"robobarista: error: expected a file, got a folder: {error.filename}", file=sys.stderr
        )
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
