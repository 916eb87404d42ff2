import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from robobarista_core import rotations
from robobarista_core.config import InterpolationConfig
from robobarista_core.errors import TrajectoryError
from robobarista_core.interpolation import (
    minimum_normalized_length,
    normalize_length,
    segments,
    smooth,
    smooth_batch,
)
from robobarista_core.trajectory import Trajectory, Waypoint
from tests.core.reference_interpolation import smooth_reference
from tests.core.strategies import trajectories

STEP_M = 0.01
STEP_RAD = np.radians(5.0)


def _moves(traj: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distances, angles and same-state flags of consecutive waypoints."""
    d = np.linalg.norm(np.diff(traj.translations, axis=0), axis=1)
    a = rotations.angle_between(traj.rotations[:-1], traj.rotations[1:])
    same = traj.gripper[1:] == traj.gripper[:-1]
    return d, a, same


def test_smooth_straight_line_has_ceil_steps_plus_last():
    traj = Trajectory.from_waypoints(
        [Waypoint.make("open", [0, 0, 0]), Waypoint.make("open", [0.095, 0, 0])]
    )
    out = smooth(traj)
    assert len(out) == 11  # ceil(9.5) = 10 steps, start included, plus the last
    np.testing.assert_allclose(out.translations[:, 0], np.append(np.arange(10) * 0.0095, 0.095))


def test_smooth_rotation_uses_angle_steps():
    q = rotations.from_axis_angle([0, 0, 1], np.radians(22.0))
    traj = Trajectory.from_waypoints(
        [Waypoint.make("open", [0, 0, 0]), Waypoint.make("open", [0, 0, 0], q)]
    )
    out = smooth(traj)
    assert len(out) == 6  # ceil(22 / 5) = 5 steps + last
    _, angles, _ = _moves(out)
    np.testing.assert_allclose(angles, np.radians(22.0) / 5, rtol=1e-9)


@given(trajectories(max_size=6))
def test_smooth_steps_are_small_and_never_cross_gripper_changes(traj):
    out = smooth(traj)
    d, a, same = _moves(out)
    assert np.all(d[same] <= STEP_M * (1 + 1e-9))
    assert np.all(a[same] <= STEP_RAD * (1 + 1e-6))
    # A change of state is a held pose, never interpolated.
    assert np.all(d[~same] == 0)
    assert out.gripper_sequence == traj.gripper_sequence


@given(trajectories(max_size=6))
def test_smooth_keeps_every_original_waypoint_in_order(traj):
    out = smooth(traj)
    k = 0
    for wp in traj:
        while k < len(out) and not np.array_equal(out.translations[k], wp.translation):
            k += 1
        assert k < len(out), "an original waypoint is missing from the smooth trajectory"
        k += 1
    assert np.array_equal(out.translations[-1], traj.translations[-1])


@given(trajectories(max_size=6))
def test_smooth_is_idempotent(traj):
    once = smooth(traj)
    assert smooth(once).allclose(once, atol=1e-12)


def test_smooth_respects_config_step():
    traj = Trajectory.from_waypoints(
        [Waypoint.make("open", [0, 0, 0]), Waypoint.make("open", [0.1, 0, 0])]
    )
    assert len(smooth(traj, InterpolationConfig(max_step_m=0.02))) == 6


@given(trajectories(max_size=6), st.integers(min_value=0, max_value=40))
def test_normalize_length_is_exact_and_keeps_gripper_changes(traj, extra):
    n = minimum_normalized_length(traj) + extra
    out = normalize_length(traj, n)
    assert len(out) == n
    assert out.gripper_sequence == traj.gripper_sequence
    np.testing.assert_array_equal(out.translations[0], traj.translations[0])
    np.testing.assert_array_equal(out.translations[-1], traj.translations[-1])
    # The pose at which each gripper change happens is kept.
    for (a, _b), (oa, _ob) in zip(segments(traj), segments(out), strict=True):
        np.testing.assert_array_equal(out.translations[oa], traj.translations[a])


def test_normalize_length_spaces_samples_evenly_on_a_line():
    traj = Trajectory.from_waypoints(
        [
            Waypoint.make("open", [0, 0, 0]),
            Waypoint.make("open", [0.01, 0, 0]),
            Waypoint.make("open", [0.1, 0, 0]),
        ]
    )
    out = normalize_length(traj, 5)
    np.testing.assert_allclose(out.translations[:, 0], [0, 0.025, 0.05, 0.075, 0.1], atol=1e-12)


def test_normalize_length_splits_samples_by_segment_length():
    traj = Trajectory.from_waypoints(
        [
            Waypoint.make("open", [0, 0, 0]),
            Waypoint.make("open", [0.3, 0, 0]),
            Waypoint.make("close", [0.3, 0.1, 0]),
        ]
    )
    out = normalize_length(traj, 12)
    counts = [b - a for a, b in segments(out)]
    assert sum(counts) == 12
    assert counts[0] > counts[1]  # the 30 cm segment gets more samples than the 10 cm one


def test_normalize_length_too_short_says_how_many_are_needed():
    traj = Trajectory.from_waypoints(
        [
            Waypoint.make("open", [0, 0, 0]),
            Waypoint.make("open", [0.1, 0, 0]),
            Waypoint.make("close", [0.2, 0, 0]),
            Waypoint.make("open", [0.3, 0, 0]),
        ]
    )
    needed = minimum_normalized_length(traj)
    assert needed == 6
    with pytest.raises(TrajectoryError, match=f"at least {needed}"):
        normalize_length(traj, needed - 1)


def _same_bits(a: Trajectory, b: Trajectory) -> bool:
    return (
        np.array_equal(a.gripper, b.gripper)
        and np.array_equal(a.translations, b.translations)
        and np.array_equal(a.rotations, b.rotations)
    )


@given(st.lists(trajectories(max_size=7), min_size=1, max_size=6))
def test_smooth_batch_gives_the_reference_bits_for_each_trajectory(batch):
    """Vectorised over many trajectories, the smoothing is the waypoint-by-waypoint
    definition to the last bit (so DTW-MT, features and the parity vectors are unchanged)."""
    smoothed = smooth_batch(batch)
    assert len(smoothed) == len(batch)
    for k, traj in enumerate(batch):
        want = smooth_reference(traj)
        assert _same_bits(smoothed.trajectory(k), want)
        assert _same_bits(smooth(traj), want)


def test_smooth_batch_of_the_synthetic_crowd_is_the_reference():
    from robobarista_core.synth import SynthConfig, generate

    demos = generate(SynthConfig(objects=12, seed=3)).demonstrations("crowd")
    batch = [d.trajectory for d in demos]
    smoothed = smooth_batch(batch)
    assert all(_same_bits(smoothed.trajectory(k), smooth_reference(t)) for k, t in enumerate(batch))
    assert len(smooth_batch([])) == 0
