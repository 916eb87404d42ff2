"""The ``robobarista`` commands that make and describe datasets: ``dataset-info``,
``dataset-stats``, ``synth`` and ``dataset-from-arrays`` (see :mod:`robobarista_core.cli`)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any


def _cmd_dataset_info(args: argparse.Namespace) -> int:
    from robobarista_core.dataset import read_dataset

    dataset = read_dataset(args.dataset)
    print(json.dumps(dataset.summary()))
    return 0


def _cmd_dataset_stats(args: argparse.Namespace) -> int:
    from robobarista_core.dataset import read_dataset
    from robobarista_core.synth.calibration import statistics

    print(json.dumps(statistics(read_dataset(args.dataset))))
    return 0


def _write_with_progress(dataset: Any, out_dir: Path, *, overwrite: bool = False) -> None:
    from tqdm import tqdm

    from robobarista_core.dataset import write_dataset

    with tqdm(total=len(dataset.objects), desc="writing", unit="object", file=sys.stderr) as bar:

        def advance(_object_id: str) -> None:
            bar.update()

        write_dataset(dataset, out_dir, overwrite=overwrite, progress=advance)


def _cmd_synth(args: argparse.Namespace) -> int:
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
    _write_with_progress(dataset, args.out_dir, overwrite=args.overwrite)
    print(json.dumps(dataset.summary()))
    return 0


def _cmd_dataset_from_arrays(args: argparse.Namespace) -> int:
    from robobarista_core.dataset.arrays import dataset_from_arrays, read_arrays
    from robobarista_core.dataset.format import check_writable

    check_writable(args.out_dir)
    conversion = dataset_from_arrays(
        read_arrays(args.arrays_dir),
        pairs_per_object=args.pairs_per_object,
        folds=args.folds,
        shuffle_seed=args.shuffle_folds,
    )
    _write_with_progress(conversion.dataset, args.out_dir)
    print(json.dumps(conversion.summary()))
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


def register(sub: Any) -> None:
    """Add the dataset commands to the sub-parsers ``sub`` of ``robobarista``."""
    info = sub.add_parser("dataset-info", help="print the counts of a dataset as one JSON object")
    info.add_argument("dataset", type=Path, help="a Robobarista-format dataset folder")
    info.set_defaults(handler=_cmd_dataset_info)

    stats = sub.add_parser(
        "dataset-stats",
        help="print a dataset's crowd, transfer and language statistics beside the real crowd "
        "data's, as one JSON object",
    )
    stats.add_argument("dataset", type=Path, help="a Robobarista-format dataset folder")
    stats.set_defaults(handler=_cmd_dataset_stats)

    synth = sub.add_parser("synth", help="generate a synthetic Robobarista-format dataset")
    synth.add_argument("out_dir", type=Path, help="folder to create (must not exist or be empty)")
    synth.add_argument("--overwrite", action="store_true", help="replace the folder if it exists")
    _add_synth_options(synth)
    synth.set_defaults(handler=_cmd_synth)

    arrays = sub.add_parser(
        "dataset-from-arrays",
        help="convert the original study's public crowd arrays (l_data_248.npy, "
        "pc_data_248.npy, l_data_1225.npy, traj_data_1225.npy) into a Robobarista-format "
        "dataset",
        description="Convert the public crowd arrays into a Robobarista-format dataset: "
        "pseudo-words w000..w249 for the vocabulary indices, pseudo-objects of consecutive "
        "pairs in contiguous folds, each part's 10×10×10 grid kept (grid_objNNN_part_K.npy) "
        "and points resampled from it. Prints the counts and the choices made as JSON. "
        "See robobarista_core/dataset/arrays.py.",
    )
    arrays.add_argument("arrays_dir", type=Path, help="the folder of the four .npy files")
    arrays.add_argument("out_dir", type=Path, help="folder to create (must not exist or be empty)")
    arrays.add_argument(
        "--pairs-per-object",
        type=int,
        default=2,
        help="consecutive (part, instruction) pairs per pseudo-object (default: %(default)s)",
    )
    arrays.add_argument(
        "--folds",
        type=int,
        default=5,
        help="folds of contiguous pseudo-objects, in folds.json (default: %(default)s)",
    )
    arrays.add_argument(
        "--shuffle-folds",
        type=int,
        default=None,
        metavar="SEED",
        help="deal the pseudo-objects to the folds in a random order of this seed instead "
        "of contiguous blocks (families of appliances then span folds)",
    )
    arrays.set_defaults(handler=_cmd_dataset_from_arrays)
