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
from pathlib import Path
from typing import Any

from robobarista_core.errors import RobobaristaError

Handler = Callable[[argparse.Namespace], int]


def _cmd_compare_trajectories(args: argparse.Namespace) -> int:
    from robobarista_core.config import DTWConfig
    from robobarista_core.dtw import dtw_mt
    from robobarista_core.trajectory_format import read_trajectory

    config = DTWConfig(
        alpha_t_m=args.alpha_t, alpha_r_deg=args.alpha_r, beta=args.beta, gamma=args.gamma
    )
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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="robobarista",
        description="Robobarista: crowd-sourced manipulation demonstrations and trajectory "
        "transfer.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    compare = sub.add_parser("compare-trajectories", help="print the DTW-MT of two trajectories")
    compare.add_argument("a", type=Path, help="trajectory file (Robobarista text format)")
    compare.add_argument("b", type=Path, help="trajectory file (Robobarista text format)")
    from robobarista_core.config import DTWConfig

    published = DTWConfig()
    compare.add_argument(
        "--alpha-t",
        type=float,
        default=published.alpha_t_m,
        help="α_T in metres (default: %(default)s)",
    )
    compare.add_argument(
        "--alpha-r",
        type=float,
        default=published.alpha_r_deg,
        help="α_R in degrees (default: %(default)s)",
    )
    compare.add_argument(
        "--beta",
        type=float,
        default=published.beta,
        help="β, the gripper-mismatch factor (default: %(default)s)",
    )
    compare.add_argument(
        "--gamma",
        type=float,
        default=published.gamma,
        help="γ of the weights exp(−γ‖t‖) (default: %(default)s)",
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
