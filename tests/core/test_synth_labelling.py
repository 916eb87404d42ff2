"""Parts labelled as an admin would: whole supervoxels of the scan (synth/labelling.py)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from robobarista_core.dataset import Dataset
from robobarista_core.dataset.appliance import object_appliance_model
from robobarista_core.errors import ConfigError
from robobarista_core.part_frame import part_frame_from_points
from robobarista_core.synth import SynthConfig, generate
from robobarista_core.synth.config import LABELLED_SUPERVOXEL_M
from robobarista_core.synth.labelling import labelled_parts


def _config(**switches: Any) -> SynthConfig:
    """Six objects of seed 3, labelled as ``switches`` say."""
    return SynthConfig(objects=6, seed=3, **switches)


@pytest.fixture(scope="module")
def exact() -> Dataset:
    return generate(_config(labelled_supervoxel_m=0))


@pytest.fixture(scope="module")
def labelled() -> Dataset:
    """The default: parts labelled on 4 cm supervoxels."""
    config = _config()
    assert config.labelled_supervoxel_m == LABELLED_SUPERVOXEL_M == 0.04
    return generate(config)


def _true_and_foreign(exact: Dataset, labelled: Dataset) -> tuple[list[float], list[float]]:
    """Per part: the share of its own points labelled, the share of others in its label."""
    kept, foreign = [], []
    for oid, obj in labelled.objects.items():
        truth, scene = exact.objects[oid].scene, obj.scene
        assert truth is not None and scene is not None
        for pid in obj.parts:
            own = np.isin(scene.part_indices[pid], truth.part_indices[pid])
            kept.append(own.sum() / len(truth.part_indices[pid]))
            foreign.append(1 - own.mean())
    return kept, foreign


def test_labelling_changes_the_parts_and_nothing_of_the_scan(
    exact: Dataset, labelled: Dataset
) -> None:
    assert list(labelled.objects) == list(exact.objects)
    for oid, obj in labelled.objects.items():
        other = exact.objects[oid]
        assert obj.scene is not None and other.scene is not None
        assert obj.scene.points == other.scene.points
        assert [m.steps for m in obj.manuals] == [m.steps for m in other.manuals]
        assert len(obj.crowd) == len(other.crowd)
        owners = np.concatenate(list(obj.scene.part_indices.values()))
        assert len(owners) == len(set(owners.tolist())), "a point is labelled as two parts"
    kept, foreign = _true_and_foreign(exact, labelled)
    assert np.median(kept) > 0.85, "a labelled part keeps most of its own points"
    assert max(foreign) > 0.05, "some labelled parts hold patches of the body"
    assert np.mean(foreign) < 0.3, "but they are still mostly the part"


def test_the_part_frame_is_the_labelled_clouds_and_the_motions_stay_in_place(
    exact: Dataset, labelled: Dataset
) -> None:
    """The frame moves with the labelled cloud; the demonstrations are the same motions in
    the world, expressed in the new frame."""
    moved = 0
    for oid, obj in labelled.objects.items():
        assert obj.scene is not None
        model, truth = object_appliance_model(obj), object_appliance_model(exact.objects[oid])
        for pid in obj.parts:
            frame = part_frame_from_points(obj.scene.part_points(pid))
            assert np.allclose(frame.origin_array, model.part_frames[pid].origin_array, atol=1e-5)
            assert np.allclose(frame.matrix, model.part_frames[pid].matrix, atol=1e-5)
            world = model.part_frames[pid].points_to_world(obj.parts[pid].points.xyz)
            assert np.abs(world - obj.scene.part_points(pid)).max() < 1e-4
            shift = model.part_frames[pid].origin_array - truth.part_frames[pid].origin_array
            moved += int(np.linalg.norm(shift) > 0.002)
        for new, old in zip(obj.expert, exact.objects[oid].expert, strict=True):
            here = model.part_frames[new.part_id].trajectory_to_world(new.trajectory)
            there = truth.part_frames[old.part_id].trajectory_to_world(old.trajectory)
            # Rounding in the part frame (0.1 mm) is all that differs.
            assert np.abs(here.translations - there.translations).max() < 1e-3
    assert moved > 0, "the labelled cloud moves some part frames"


def test_larger_supervoxels_take_in_more_of_the_body(exact: Dataset, labelled: Dataset) -> None:
    fine = generate(_config(labelled_supervoxel_m=0.015, with_experts=False))
    _, coarse_foreign = _true_and_foreign(exact, labelled)
    _, fine_foreign = _true_and_foreign(exact, fine)
    assert np.mean(fine_foreign) < np.mean(coarse_foreign)


def test_a_part_smaller_than_half_a_supervoxel_is_still_labelled() -> None:
    """On a plain grey plane, two 6 mm patches are too small to hold half of a 4 cm
    supervoxel: the first gets the supervoxel that holds most of its points, the second,
    in that same supervoxel, only its own points."""
    axis = np.arange(0.0, 0.2, 0.002)
    x, y = np.meshgrid(axis, axis)
    points = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, 1.0)])
    colours = np.full((len(points), 3), 128, dtype=np.uint8)
    owner = np.full(len(points), -1, dtype=np.int16)
    first = (np.abs(points[:, 0] - 0.1) < 0.003) & (np.abs(points[:, 1] - 0.1) < 0.003)
    second = (np.abs(points[:, 0] - 0.1) < 0.003) & (np.abs(points[:, 1] - 0.108) < 0.003)
    owner[first], owner[second] = 0, 1
    one, two = labelled_parts(points, colours, owner, 2, seed_size=0.04, viewpoint=(0, 0, 2))
    assert set(np.flatnonzero(first)) <= set(one.tolist())
    assert np.count_nonzero(owner[one] == -1) > 0, "the whole supervoxel, body and all"
    assert set(two.tolist()) <= set(np.flatnonzero(second))
    assert len(two) > 0 and not set(one.tolist()) & set(two.tolist())


@pytest.mark.parametrize("value", [-0.04, 0.005, 0.5, float("nan"), True])
def test_labelled_supervoxel_size_must_be_zero_or_a_supervoxel(value: float) -> None:
    with pytest.raises(ConfigError, match="labelled_supervoxel_m must be 0"):
        SynthConfig(labelled_supervoxel_m=value)
