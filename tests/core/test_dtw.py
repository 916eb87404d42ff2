"""DTW-MT: the compiled kernel against a plain reference, its properties, hand cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from robobarista_core import rotations
from robobarista_core.config import DTWConfig
from robobarista_core.dtw import (
    consensus_index,
    consensus_trajectory,
    dtw_mt,
    dtw_mt_cross,
    dtw_mt_matrix,
    dtw_mt_paired,
    pack,
)
from robobarista_core.interpolation import smooth
from robobarista_core.trajectory import GripperState, Trajectory, Waypoint
from tests.core.reference_dtw import dtw_mt_reference, dtw_mt_reference_detail

TOL = 1e-9
#: Symmetry holds only away from ties (see ``dtw_mt_reference_detail``).
NEAR_TIE = 1e-6

OPEN, CLOSED, HOLDING = GripperState.OPEN, GripperState.CLOSED, GripperState.HOLDING
IDENTITY = (0.0, 0.0, 0.0, 1.0)


def _z_rotation(degrees: float) -> tuple[float, float, float, float]:
    half = math.radians(degrees) / 2
    return (0.0, 0.0, math.sin(half), math.cos(half))


def _random_trajectory(rng: np.random.Generator, max_waypoints: int = 5) -> Trajectory:
    """A few waypoints, moves of some cm and tens of degrees, gripper changes of 3 states."""
    n = int(rng.integers(1, max_waypoints + 1))
    t = np.cumsum(rng.normal(0.0, 0.03, (n, 3)), axis=0) + rng.normal(0.0, 0.05, 3)
    q = rotations.from_axis_angle(rng.normal(size=(n, 3)), rng.uniform(-0.6, 0.6, n))
    q[rng.random(n) < 0.3] *= -1.0  # q and −q are one rotation
    states = rng.choice([OPEN, CLOSED, HOLDING], size=n, p=[0.5, 0.3, 0.2])
    return Trajectory.from_waypoints(
        Waypoint.make(GripperState(int(s)), t[k], q[k]) for k, s in enumerate(states)
    )


seeds = st.integers(0, 2**32 - 1)
examples = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@examples
@given(seeds)
def test_dtw_mt_matches_reference_random(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a, b = _random_trajectory(rng), _random_trajectory(rng)
    assert dtw_mt(a, b) == pytest.approx(dtw_mt_reference(a, b), abs=TOL, rel=TOL)


@pytest.mark.parametrize(
    "config",
    [DTWConfig(beta=0.0), DTWConfig(gamma=0.0), DTWConfig(alpha_t_m=0.02, alpha_r_deg=10.0)],
)
def test_dtw_mt_matches_reference_configs(config: DTWConfig) -> None:
    rng = np.random.default_rng(7)
    for _ in range(15):
        a, b = _random_trajectory(rng), _random_trajectory(rng)
        expected = dtw_mt_reference(a, b, config)
        assert dtw_mt(a, b, config) == pytest.approx(expected, abs=TOL, rel=TOL)


@examples
@given(seeds)
def test_dtw_mt_zero_on_identical(seed: int) -> None:
    a = _random_trajectory(np.random.default_rng(seed))
    assert dtw_mt(a, a) == 0.0


@examples
@given(seeds)
def test_dtw_mt_symmetric_and_non_negative(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a, b = _random_trajectory(rng), _random_trajectory(rng)
    assume(dtw_mt_reference_detail(a, b)[1] > NEAR_TIE)
    assume(dtw_mt_reference_detail(b, a)[1] > NEAR_TIE)
    ab, ba = dtw_mt(a, b), dtw_mt(b, a)
    assert ab >= 0.0
    assert ab == pytest.approx(ba, abs=TOL, rel=TOL)


@examples
@given(seeds)
def test_dtw_mt_stable_under_reinterpolation(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a, b = _random_trajectory(rng), _random_trajectory(rng)
    assert dtw_mt(smooth(a), b) == pytest.approx(dtw_mt(a, b), abs=TOL, rel=TOL)
    assert dtw_mt(a, smooth(b)) == pytest.approx(dtw_mt(a, b), abs=TOL, rel=TOL)


def test_dtw_mt_hand_computed_two_by_two() -> None:
    # A: open at the origin, then 1 cm along x.  B: open at the origin, then turned 5°
    # about z.  Neither needs interpolation (1 cm, 5°).  Weights: w(origin) = 1,
    # w(1 cm) = exp(−4·0.01) = e^−0.04.  With α_T = 0.0075 m and α_R = 3.75°:
    #   c00 = 0,  c01 = 1·1·(5/3.75) = 4/3,  c10 = e^−0.04·(0.01/0.0075) = (4/3)e^−0.04,
    #   c11 = e^−0.04·(4/3 + 4/3) = (8/3)e^−0.04.
    # D00 = 0, D01 = 4/3, D10 = (4/3)e^−0.04; D11 = c11 + min(0, ...) via the diagonal,
    # path (0,0) → (1,1) of length 2, so DTW-MT = (8/3)e^−0.04 / 2 = (4/3)e^−0.04 ≈ 1.2811.
    a = Trajectory.from_waypoints(
        [Waypoint.make(OPEN, (0, 0, 0)), Waypoint.make(OPEN, (0.01, 0, 0))]
    )
    b = Trajectory.from_waypoints(
        [Waypoint.make(OPEN, (0, 0, 0)), Waypoint.make(OPEN, (0, 0, 0), _z_rotation(5.0))]
    )
    assert len(smooth(a)) == 2 and len(smooth(b)) == 2
    expected = 4 / 3 * math.exp(-0.04)
    assert dtw_mt(a, b) == pytest.approx(expected, rel=1e-12)
    assert dtw_mt_reference(a, b) == pytest.approx(expected, rel=1e-12)
    # γ = 0: unit weights, so the same path gives (8/3) / 2 = 4/3.
    assert dtw_mt(a, b, DTWConfig(gamma=0.0)) == pytest.approx(4 / 3, rel=1e-12)


def test_dtw_mt_tie_prefers_diagonal() -> None:
    # A holds P0 twice; B goes P0 → P1 (1 cm along x, γ = 0, so c = 4/3 against P1).
    #   c(0,0) = c(1,0) = 0,  c(0,1) = c(1,1) = x = 4/3.
    # D(1,1) = x + min(diag D00 = 0, up D01 = x, left D10 = 0): diagonal and left tie.
    # The diagonal gives path length 2 → x/2 = 2/3; preferring left would give the
    # path (0,0) → (1,0) → (1,1) of length 3 → x/3 = 4/9.
    config = DTWConfig(gamma=0.0)
    p0 = Waypoint.make(OPEN, (0, 0, 0))
    a = Trajectory.from_waypoints([p0, p0])
    b = Trajectory.from_waypoints([p0, Waypoint.make(OPEN, (0.01, 0, 0))])
    assert dtw_mt(a, b, config) == pytest.approx(2 / 3, rel=1e-12)
    assert dtw_mt_reference(a, b, config) == pytest.approx(2 / 3, rel=1e-12)
    assert dtw_mt(a, b, config) != pytest.approx(4 / 9, rel=1e-3)


def test_dtw_mt_tie_held_pose_both_orders() -> None:
    # A: P0 → P1 → P1 (P1 held), B: P0 → P1 → P2, 1 cm steps along x; γ = 0 so c is
    # x = 4/3 per cm.  c(A, B) = [[0, x, 2x], [x, 0, x], [x, 0, x]].
    #   row 0: D = [0, x, 3x], L = [1, 2, 3]
    #   row 1: D10 = x (L 2); D11 = 0 (diag, L 2); D12 = x (left from D11 = 0, L 3)
    #   row 2: D20 = 2x (L 3); D21 = 0 (up from D11, L 3);
    #          D22 = x + min(diag D11 = 0, up D12 = x, left D21 = 0): diagonal, L 3.
    # DTW-MT(A, B) = x/3 = 4/9; preferring left would give L 4 and x/4 = 1/3.
    # Transposed (B, A): at the last cell diag D11 = 0 ties with up D12 = 0; the
    # diagonal again gives x/3, preferring up would give x/4.
    config = DTWConfig(gamma=0.0)
    p = [Waypoint.make(OPEN, (0.01 * k, 0, 0)) for k in range(3)]
    a = Trajectory.from_waypoints([p[0], p[1], p[1]])
    b = Trajectory.from_waypoints([p[0], p[1], p[2]])
    for first, second in ((a, b), (b, a)):
        assert dtw_mt(first, second, config) == pytest.approx(4 / 9, rel=1e-12)
        assert dtw_mt_reference(first, second, config) == pytest.approx(4 / 9, rel=1e-12)


def test_dtw_mt_beta_zero_ignores_gripper_mismatch() -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        a, b = _random_trajectory(rng), _random_trajectory(rng)
        closed = Trajectory(np.full(len(b), CLOSED), b.translations, b.rotations)
        opened = Trajectory(np.full(len(b), OPEN), b.translations, b.rotations)
        all_open = Trajectory(np.full(len(a), OPEN), a.translations, a.rotations)
        free = DTWConfig(beta=0.0)
        assert dtw_mt(a, closed, free) == dtw_mt(a, opened, free)
        # β = 1 doubles every cost where the states differ: all of them here, exactly.
        assert dtw_mt(all_open, closed) == 2.0 * dtw_mt(all_open, opened)


def test_dtw_mt_gamma_zero_gives_unit_weights() -> None:
    rng = np.random.default_rng(4)
    a, b = _random_trajectory(rng), _random_trajectory(rng)
    far = np.array([0.5, -0.3, 0.2])
    unit = DTWConfig(gamma=0.0)
    a_far = a.with_poses(a.translations + far, a.rotations)
    b_far = b.with_poses(b.translations + far, b.rotations)
    assert dtw_mt(a_far, b_far, unit) == pytest.approx(dtw_mt(a, b, unit), rel=1e-6)
    # With γ > 0 the same shift away from the part shrinks the distance.
    assert dtw_mt(a_far, b_far) < dtw_mt(a, b)


def test_dtw_mt_matrix_equals_pairwise() -> None:
    rng = np.random.default_rng(5)
    trajs = [_random_trajectory(rng) for _ in range(7)]
    matrix = dtw_mt_matrix(trajs)
    assert matrix.shape == (7, 7)
    assert np.array_equal(matrix, matrix.T)
    assert np.all(np.diag(matrix) == 0.0)
    for i in range(7):
        for j in range(i + 1, 7):
            assert matrix[i, j] == dtw_mt(trajs[i], trajs[j])
    assert np.array_equal(dtw_mt_matrix(pack(trajs)), matrix)


def test_dtw_mt_cross_shape_and_values() -> None:
    rng = np.random.default_rng(6)
    a = [_random_trajectory(rng) for _ in range(3)]
    b = [_random_trajectory(rng) for _ in range(4)]
    cross = dtw_mt_cross(a, b)
    assert cross.shape == (3, 4)
    for i in range(3):
        for j in range(4):
            assert cross[i, j] == dtw_mt(a[i], b[j])
    assert np.array_equal(dtw_mt_cross(pack(a), pack(b)), cross)


def test_consensus_picks_least_mean_distance() -> None:
    rng = np.random.default_rng(8)
    trajs = [_random_trajectory(rng) for _ in range(6)]
    matrix = dtw_mt_matrix(trajs)
    means = [sum(dtw_mt(t, u) for u in trajs if u is not t) / 5 for t in trajs]
    best = int(np.argmin(means))
    assert consensus_index(matrix) == best
    assert consensus_trajectory(trajs) == trajs[best]


def test_consensus_index_single_and_ties() -> None:
    assert consensus_index(np.zeros((1, 1))) == 0
    assert consensus_index(np.array([[0.0, 1.0], [1.0, 0.0]])) == 0
    with pytest.raises(ValueError, match="empty"):
        consensus_trajectory([])


def test_dtw_mt_matrix_with_progress_on_many_pairs() -> None:
    rng = np.random.default_rng(9)
    trajs = [_random_trajectory(rng, max_waypoints=2) for _ in range(330)]
    matrix = dtw_mt_matrix(trajs, progress="test")
    assert matrix[3, 200] == dtw_mt(trajs[3], trajs[200])


def test_dtw_mt_paired_matches_pairwise_calls() -> None:
    rng = np.random.default_rng(11)
    a = [_random_trajectory(rng) for _ in range(5)]
    b = [_random_trajectory(rng) for _ in range(5)]
    paired = dtw_mt_paired(a, b)
    assert paired.shape == (5,)
    for k in range(5):
        assert paired[k] == dtw_mt(a[k], b[k])
    with pytest.raises(ValueError, match="as many trajectories"):
        dtw_mt_paired(a, b[:2])
