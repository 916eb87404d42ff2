"""The ``robobarista`` command line.

Each sub-command is a small function from parsed arguments to an exit code.
Results go to stdout; progress bars and errors go to stderr. A domain error
(bad file, bad value) prints ``robobarista: error: ...`` and exits with 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections.abc import Callable, Sequence
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any, NoReturn

from robobarista_core.config import GROUND_TRUTH_CHOICES, DTWConfig
from robobarista_core.errors import RobobaristaError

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


def _cmd_dataset_info(args: argparse.Namespace) -> int:
    from robobarista_core.dataset import read_dataset

    dataset = read_dataset(args.dataset)
    print(json.dumps(dataset.summary()))
    return 0


def _cmd_synth(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from robobarista_core.dataset import write_dataset
    from robobarista_core.dataset.format import check_writable
    from robobarista_core.synth import SynthConfig, generate

    sizes = {
        f.name: getattr(args, f.name)
        for f in dataclasses.fields(SynthConfig)
        if getattr(args, f.name, None) is not None
    }
    config = SynthConfig(**sizes)
    check_writable(args.out_dir, overwrite=args.overwrite)
    dataset = generate(config, progress=True)
    with tqdm(total=len(dataset.objects), desc="writing", unit="object", file=sys.stderr) as bar:

        def advance(_object_id: str) -> None:
            bar.update()

        write_dataset(dataset, args.out_dir, overwrite=args.overwrite, progress=advance)
    print(json.dumps(dataset.summary()))
    return 0


def _read_query_points(path: Path) -> Any:
    """A point cloud file: the dataset's ``x,y,z[,r,g,b]`` text, or PLY / PCD (open3d)."""
    from robobarista_core.dataset import PointCloud
    from robobarista_core.dataset.format import read_point_cloud

    if path.suffix.lower() not in (".ply", ".pcd"):
        return read_point_cloud(path)
    import numpy as np
    import open3d as o3d

    if not path.is_file():
        raise FileNotFoundError(2, "no such file", str(path))
    cloud = o3d.io.read_point_cloud(path)
    xyz = np.asarray(cloud.points)
    if len(xyz) == 0:
        raise RobobaristaError(f"{path}: no points could be read")
    rgb = (np.asarray(cloud.colors) * 255).round() if cloud.has_colors() else None
    return PointCloud.make(xyz, rgb)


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

    model = load(args.model_dir)
    points = _read_query_points(args.point_cloud)
    if not args.instruction.strip():
        raise RobobaristaError("the instruction is empty")
    if args.world_frame:
        frame = part_frame_from_points(points.xyz)
        local = PointCloud.make(frame.points_to_part(points.xyz), points.rgb)
        trajectory = frame.trajectory_to_world(model.predict(local, args.instruction))
    else:
        trajectory = model.predict(points, args.instruction)
    sys.stdout.write(format_trajectory(trajectory))
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from robobarista_core.dataset import read_dataset
    from robobarista_core.learning import model_names
    from robobarista_core.learning.evaluation import cross_validate
    from robobarista_core.learning.report import markdown_table, write_report

    dataset = read_dataset(args.dataset)
    names = [n.strip() for n in args.models.split(",") if n.strip()] if args.models else None
    result = cross_validate(
        dataset,
        names or model_names(),
        jobs=args.jobs,
        progress=True,
        n_folds=args.folds,
        truth=args.ground_truth,
    )
    written = write_report(result, args.out)
    sys.stdout.write(markdown_table(result))
    for path in written:
        print(f"wrote {path}", file=sys.stderr)
    return 0


def _add_synth_options(parser: argparse.ArgumentParser) -> None:
    """One option per field of :class:`SynthConfig`, so sizes are never listed twice."""
    from robobarista_core.synth import SynthConfig

    defaults = SynthConfig()
    for f in dataclasses.fields(SynthConfig):
        if not f.init:
            continue
        value: Any = getattr(defaults, f.name)
        flag = "--" + f.name.replace("_", "-")
        help_text = f.metadata.get("help", "") + f" (default: {value})"
        if isinstance(value, bool):
            parser.add_argument(
                flag,
                dest=f.name,
                action=argparse.BooleanOptionalAction,
                default=None,
                help=help_text,
            )
        elif isinstance(value, (int, float)):
            parser.add_argument(flag, dest=f.name, type=type(value), default=None, help=help_text)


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

    info = sub.add_parser("dataset-info", help="print the counts of a dataset as one JSON object")
    info.add_argument("dataset", type=Path, help="a Robobarista-format dataset folder")
    info.set_defaults(handler=_cmd_dataset_info)

    synth = sub.add_parser("synth", help="generate a synthetic Robobarista-format dataset")
    synth.add_argument("out_dir", type=Path, help="folder to create (must not exist or be empty)")
    synth.add_argument("--overwrite", action="store_true", help="replace the folder if it exists")
    _add_synth_options(synth)
    synth.set_defaults(handler=_cmd_synth)

    train = sub.add_parser("train", help="fit a transfer model on a dataset and save it")
    train.add_argument("dataset", type=Path, help="a Robobarista-format dataset folder")
    train.add_argument("--model", required=True, help="registry name, e.g. ours, dme, chance")
    train.add_argument("--out", type=Path, required=True, help="folder to save the model in")
    train.set_defaults(handler=_cmd_train)

    predict = sub.add_parser(
        "predict", help="print the trajectory for a part and an instruction (text format)"
    )
    predict.add_argument("model_dir", type=Path, help="a folder written by `robobarista train`")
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
        help="folder for results.json, results.md and plots",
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
    evaluate.set_defaults(handler=_cmd_evaluate)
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
