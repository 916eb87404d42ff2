"""``lssvm-kinematic``: a latent structured SVM whose latent variable is the part's joint.

How a part is operated depends on its kinematic structure. The latent variable
h = (type, centre, axis) with type ∈ {revolute, prismatic, fixed} is never
labelled; it is inferred from the point cloud p and the trajectory τ:

- the trajectory's *operating segment* (the waypoints where it holds the part, else
  the contiguous run nearest the part) is fitted as a rotation about an axis
  (the relative rotation of the gripper, or else a circle through the positions;
  centre by least squares on t_k − c = R_k (t_s − c)), and as a line (principal
  direction of the positions): :func:`fit_motion`;
- candidate axes are the fitted one and the point cloud's principal directions and
  part-frame axes; :func:`fit_joint` is the geometric best guess (no learning), used
  to initialise the latent variables of the ground truth.

Joint features: those of the ``ssvm`` baseline (x(p, l) ⊗ ψ(τ)) plus, for the latent
type only, a type prior from x(p, l), the goodness of fit of τ's motion to that joint
(sweep, residual, alignment of the candidate axis with the fitted one, distance of the
centre from the part's points, verticality of the axis) and a bias per axis source.
Score of a pool trajectory: w·φ maximised over h. Training: CCCP alternation (impute
h for each ground truth by argmax, then solve the SSVM with loss-augmented inference
over pool × latent; Yu & Joachims 2009), DTW-MT as the loss, λ by inner CV by object.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from robobarista_core import rotations
from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.errors import ConfigError
from robobarista_core.learning.base import ModelConfig, PoolModel, register
from robobarista_core.learning.features import Vocabulary
from robobarista_core.learning.models.shape_features import downsample
from robobarista_core.learning.models.ssvm import (
    QueryEncoder,
    restricted,
    select_by_inner_cv,
    trajectory_vectors,
)
from robobarista_core.learning.training_data import prepare
from robobarista_core.trajectory import GripperState, Trajectory

FloatArray = NDArray[np.float64]
JointType = Literal["revolute", "prismatic", "fixed"]
JOINT_TYPES: tuple[JointType, ...] = ("revolute", "prismatic", "fixed")
REVOLUTE, PRISMATIC, FIXED = 0, 1, 2
#: Axis candidates: the fitted axis, 3 principal directions of p, part-frame x, y, z.
N_AXES = 7
_CONTACT_M = 0.03
_MIN_ROTATION = math.radians(8.0)
_MIN_MOTION_M = 0.01


@dataclass(frozen=True)
class KinematicJoint:
    """A latent joint: its type, a centre (3,) and a unit axis (3,), part frame."""

    type: JointType
    centre: tuple[float, float, float]
    axis: tuple[float, float, float]


@dataclass(frozen=True)
class MotionFit:
    """What the operating segment of a trajectory says about the joint.

    ``rotation`` (rad) and ``rotation_axis``: the gripper's relative rotation over the
    segment; ``centre``, ``revolute_axis``, ``sweep`` (rad) and ``revolute_residual``
    (m): the best rotation about an axis; ``direction``, ``displacement`` (m) and
    ``line_residual`` (m): the best line.
    """

    rotation: float
    centre: FloatArray
    revolute_axis: FloatArray
    sweep: float
    revolute_residual: float
    direction: FloatArray
    displacement: float
    line_residual: float


def operating_segment(trajectory: Trajectory) -> tuple[FloatArray, FloatArray]:
    """Positions (k, 3) and rotations (k, 4) of the waypoints that operate the part.

    The waypoints in the holding state if there are two or more; else the contiguous
    run around the waypoint nearest the part (origin) that stays within 3 cm of that
    nearest distance.
    """
    t, q = trajectory.translations, trajectory.rotations
    holding = np.flatnonzero(trajectory.gripper == GripperState.HOLDING)
    if len(holding) >= 2:
        return t[holding[0] : holding[-1] + 1], q[holding[0] : holding[-1] + 1]
    distance = np.linalg.norm(t, axis=1)
    nearest = int(np.argmin(distance))
    near = distance <= distance[nearest] + _CONTACT_M
    start = nearest
    while start > 0 and near[start - 1]:
        start -= 1
    end = nearest
    while end + 1 < len(t) and near[end + 1]:
        end += 1
    return t[start : end + 1], q[start : end + 1]


def _unit(v: FloatArray, fallback: FloatArray) -> FloatArray:
    norm = float(np.linalg.norm(v))
    return v / norm if norm > 1e-9 else fallback


def _canonical(axis: FloatArray) -> FloatArray:
    """An axis with its largest component positive (axes are unsigned here)."""
    return axis if axis[int(np.argmax(np.abs(axis)))] >= 0 else -axis


def fit_motion(trajectory: Trajectory) -> MotionFit:
    """Fit a rotation about an axis and a line to the operating segment."""
    t, q = operating_segment(trajectory)
    z = np.array([0.0, 0.0, 1.0])
    start, end = t[0], t[-1]
    # Line: principal direction of the positions.
    centred = t - t.mean(axis=0)
    if len(t) >= 2 and float(np.abs(centred).max()) > 1e-9:
        _, _, vt = np.linalg.svd(centred, full_matrices=False)
        direction = _canonical(vt[0])
        along = centred @ direction
        line_residual = float(
            np.sqrt(np.mean(np.sum((centred - np.outer(along, direction)) ** 2, 1)))
        )
    else:
        direction, line_residual = z.copy(), 0.0
    displacement = float(np.linalg.norm(end - start))
    # Rotation of the gripper over the segment.
    relative = rotations.multiply(q, rotations.conjugate(q[0]))  # q_k q_s⁻¹ (k, 4)
    relative *= np.where(relative[:, 3:] < 0, -1.0, 1.0)
    angles = 2.0 * np.arctan2(np.linalg.norm(relative[:, :3], axis=1), relative[:, 3])
    k_max = int(np.argmax(angles))
    rotation = float(angles[k_max])
    if rotation >= _MIN_ROTATION:
        axis = _canonical(_unit(relative[k_max, :3], z))
        R = rotations.to_matrix(relative)  # (k, 3, 3)
        A = (np.eye(3)[None] - R).reshape(-1, 3)
        b = (t - np.einsum("kij,j->ki", R, start)).reshape(-1)
        centre = np.linalg.lstsq(A, b, rcond=None)[0]  # min-norm: nearest the part origin
        predicted = np.einsum("kij,j->ki", R, start - centre) + centre
        residual = float(np.sqrt(np.mean(np.sum((t - predicted) ** 2, axis=1))))
        sweep = rotation
    else:
        axis, centre, residual, sweep = _circle_fit(t, direction)
    return MotionFit(
        rotation=rotation,
        centre=centre,
        revolute_axis=axis,
        sweep=sweep,
        revolute_residual=residual,
        direction=direction,
        displacement=displacement,
        line_residual=line_residual,
    )


def _circle_fit(
    t: FloatArray, direction: FloatArray
) -> tuple[FloatArray, FloatArray, float, float]:
    """Axis, centre, sweep and residual of a circle through positions ``t`` (k, 3)."""
    if len(t) < 3:
        return _perpendicular(direction), t.mean(axis=0), 1.0, 0.0
    mean = t.mean(axis=0)
    centred = t - mean
    _, s, vt = np.linalg.svd(centred, full_matrices=False)
    if s[1] < 1e-4:  # collinear: a circle of infinite radius; say it fits badly
        return _canonical(vt[-1]) if len(vt) == 3 else _perpendicular(direction), mean, 1.0, 0.0
    u, v = vt[0], vt[1]
    xy = np.column_stack([centred @ u, centred @ v])
    # Kåsa fit: x² + y² = 2ax + 2by + c.
    M = np.column_stack([2 * xy, np.ones(len(xy))])
    a, b, c = np.linalg.lstsq(M, (xy**2).sum(1), rcond=None)[0]
    radius = math.sqrt(max(c + a * a + b * b, 0.0))
    residual = float(np.sqrt(np.mean((np.linalg.norm(xy - [a, b], axis=1) - radius) ** 2)))
    angles = np.unwrap(np.arctan2(xy[:, 1] - b, xy[:, 0] - a))
    sweep = float(abs(angles[-1] - angles[0]))
    axis = _canonical(np.cross(u, v))
    return axis, mean + a * u + b * v, residual, sweep


def _perpendicular(direction: FloatArray) -> FloatArray:
    other = np.array([0.0, 0.0, 1.0]) if abs(direction[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    return _canonical(_unit(np.cross(direction, other), other))


def geometric_type(fit: MotionFit) -> int:
    """The joint type that explains the motion best, without learning."""
    if fit.rotation < _MIN_ROTATION and fit.displacement < _MIN_MOTION_M:
        return FIXED
    if fit.rotation >= _MIN_ROTATION:
        return REVOLUTE
    arc = fit.sweep >= math.radians(15.0) and fit.revolute_residual < 0.5 * fit.line_residual
    return REVOLUTE if arc else PRISMATIC


def fit_joint(trajectory: Trajectory) -> KinematicJoint:
    """The geometric best-guess joint of a trajectory's operating segment."""
    fit = fit_motion(trajectory)
    kind = geometric_type(fit)
    axis = fit.revolute_axis if kind == REVOLUTE else fit.direction
    centre = fit.centre if kind == REVOLUTE else operating_segment(trajectory)[0][0]
    return KinematicJoint(
        JOINT_TYPES[kind],
        (float(centre[0]), float(centre[1]), float(centre[2])),
        (float(axis[0]), float(axis[1]), float(axis[2])),
    )


# -- latent features -------------------------------------------------------------------
@dataclass
class MotionTable:
    """:func:`fit_motion` of many trajectories as arrays (one row each)."""

    scalars: FloatArray  # (P, 7): rotation, sweep, rev residual, displacement, line res, ...
    centres: FloatArray  # (P, 3)
    revolute_axes: FloatArray  # (P, 3)
    directions: FloatArray  # (P, 3)
    geometric: NDArray[np.int64]  # (P,)

    @classmethod
    def build(cls, trajectories: list[Trajectory]) -> MotionTable:
        fits = [fit_motion(t) for t in trajectories]
        return cls(
            scalars=np.array(
                [
                    [f.rotation, f.sweep, f.revolute_residual, f.displacement, f.line_residual]
                    for f in fits
                ]
            ).reshape(-1, 5),
            centres=np.array([f.centre for f in fits]).reshape(-1, 3),
            revolute_axes=np.array([f.revolute_axis for f in fits]).reshape(-1, 3),
            directions=np.array([f.direction for f in fits]).reshape(-1, 3),
            geometric=np.array([geometric_type(f) for f in fits], dtype=np.int64),
        )

    def subset(self, index: NDArray[np.int64]) -> MotionTable:
        return MotionTable(
            self.scalars[index],
            self.centres[index],
            self.revolute_axes[index],
            self.directions[index],
            self.geometric[index],
        )

    def type_scalars(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Per-type trajectory-only features, O(1) scaled: rev (P, 4), pris (P, 4), fixed (P, 3)."""
        rotation, sweep, rev_res, disp, line_res = self.scalars.T
        ones = np.ones(len(rotation))
        rev = np.column_stack([ones, sweep / math.pi, np.minimum(rev_res / 0.01, 3.0), disp / 0.05])
        pris = np.column_stack(
            [
                ones,
                np.minimum(disp / 0.05, 3.0),
                np.minimum(line_res / 0.01, 3.0),
                rotation / math.pi,
            ]
        )
        fixed = np.column_stack([ones, np.minimum(disp / 0.05, 3.0), rotation / math.pi])
        return rev, pris, fixed


@dataclass
class QueryGeometry:
    """What the latent features need of a query point cloud."""

    axes: FloatArray  # (N_AXES − 1, 3): principal directions then part-frame x, y, z
    tree: Any  # cKDTree of the downsampled points

    @classmethod
    def of(cls, xyz: FloatArray) -> QueryGeometry:
        points = downsample(xyz)
        if len(points) == 0:
            points = np.zeros((1, 3))
        centred = points - points.mean(axis=0)
        _, vectors = np.linalg.eigh(centred.T @ centred + 1e-12 * np.eye(3))
        principal = np.array([_canonical(v) for v in vectors[:, ::-1].T])
        return cls(np.concatenate([principal, np.eye(3)]), cKDTree(points))


N_REV = 4 + 3  # scalars, alignment, centre distance, |a·z|
N_PRIS = 4 + 2  # scalars, alignment, |a·z|
N_FIXED = 3


@numba.njit(cache=True, nogil=True)
def _latent_scores(
    rev_j: FloatArray,
    rev_i: FloatArray,
    rev_align_w: float,
    rev_centre_w: float,
    rev_ik: FloatArray,
    rev_align: FloatArray,
    centre_distance: FloatArray,
    pris_j: FloatArray,
    pris_i: FloatArray,
    pris_align_w: float,
    pris_ik: FloatArray,
    pris_align: FloatArray,
    fixed_j: FloatArray,
    fixed_i: FloatArray,
) -> tuple[FloatArray, NDArray[np.int64], NDArray[np.int64]]:  # pragma: no cover - compiled
    """max over (type, axis) of the latent score; first maximum wins (rev, pris, fixed)."""
    n, P, K = rev_align.shape
    best = np.empty((n, P))
    kind = np.zeros((n, P), dtype=np.int64)
    axis = np.zeros((n, P), dtype=np.int64)
    for i in range(n):
        for j in range(P):
            rev_best = -np.inf
            rev_k = 0
            base = rev_j[j] + rev_i[i] + rev_centre_w * centre_distance[i, j]
            for k in range(K):
                v = base + rev_align_w * rev_align[i, j, k] + rev_ik[i, k]
                if v > rev_best:
                    rev_best = v
                    rev_k = k
            pris_best = -np.inf
            pris_k = 0
            base = pris_j[j] + pris_i[i]
            for k in range(K):
                v = base + pris_align_w * pris_align[i, j, k] + pris_ik[i, k]
                if v > pris_best:
                    pris_best = v
                    pris_k = k
            fixed = fixed_j[j] + fixed_i[i]
            if rev_best >= pris_best and rev_best >= fixed:
                best[i, j] = rev_best
                axis[i, j] = rev_k
            elif pris_best >= fixed:
                best[i, j] = pris_best
                kind[i, j] = 1
                axis[i, j] = pris_k
            else:
                best[i, j] = fixed
                kind[i, j] = 2
    return best, kind, axis


@dataclass
class LatentTerms:
    """Latent feature pieces of n queries × P trajectories × axis candidates.

    The feature vector of type t at (i, j, k) is [trajectory scalars_t[j], geometry
    terms (i, j, k), one-hot(k), x_i]; scores are computed piecewise, never stored whole.
    """

    X: FloatArray  # (n, dx)
    rev: FloatArray  # (P, 4)
    pris: FloatArray  # (P, 4)
    fixed: FloatArray  # (P, 3)
    rev_align: FloatArray  # (n, P, K)
    pris_align: FloatArray  # (n, P, K)
    centre_distance: FloatArray  # (n, P)
    verticality: FloatArray  # (n, K)

    @classmethod
    def build(
        cls, X: FloatArray, geometries: list[QueryGeometry], table: MotionTable
    ) -> LatentTerms:
        rev, pris, fixed = table.type_scalars()
        n, P = len(geometries), len(table.centres)
        rev_align = np.ones((n, P, N_AXES))
        pris_align = np.ones((n, P, N_AXES))
        centre_distance = np.zeros((n, P))
        verticality = np.zeros((n, N_AXES))
        for i, g in enumerate(geometries):
            rev_align[i, :, 1:] = np.abs(table.revolute_axes @ g.axes.T)
            pris_align[i, :, 1:] = np.abs(table.directions @ g.axes.T)
            distance, _ = g.tree.query(table.centres)
            centre_distance[i] = np.minimum(np.asarray(distance) / 0.05, 3.0)
            verticality[i, 1:] = np.abs(g.axes[:, 2])
        # k = 0 (the fitted axis) has alignment 1 and verticality 0 by construction.
        return cls(X, rev, pris, fixed, rev_align, pris_align, centre_distance, verticality)

    @property
    def dims(self) -> tuple[int, int, int]:
        dx = self.X.shape[1]
        return N_REV + N_AXES + dx, N_PRIS + N_AXES + dx, N_FIXED + dx

    def scores(
        self, theta: tuple[FloatArray, FloatArray, FloatArray]
    ) -> tuple[FloatArray, NDArray[np.int64], NDArray[np.int64]]:
        """Best latent score (n, P), its type (n, P) and axis index (n, P)."""
        tr, tp, tf = theta
        dx = self.X.shape[1]
        return _latent_scores(
            self.rev @ tr[:4],
            self.X @ tr[-dx:],
            float(tr[4]),
            float(tr[5]),
            tr[6] * self.verticality + tr[N_REV : N_REV + N_AXES][None, :],
            self.rev_align,
            self.centre_distance,
            self.pris @ tp[:4],
            self.X @ tp[-dx:],
            float(tp[4]),
            tp[5] * self.verticality + tp[N_PRIS : N_PRIS + N_AXES][None, :],
            self.pris_align,
            self.fixed @ tf[:N_FIXED],
            self.X @ tf[-dx:],
        )

    def features(
        self,
        rows: NDArray[np.int64],
        cols: NDArray[np.int64],
        kind: NDArray[np.int64],
        axis: NDArray[np.int64],
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Summed latent feature vectors of the chosen (i, j, type, k), per type."""
        out = []
        for t in (REVOLUTE, PRISMATIC, FIXED):
            m = kind == t
            i, j, k = rows[m], cols[m], axis[m]
            x_sum = self.X[i].sum(axis=0)
            if t == FIXED:
                out.append(np.concatenate([self.fixed[j].sum(axis=0), x_sum]))
                continue
            scalars = (self.rev if t == REVOLUTE else self.pris)[j].sum(axis=0)
            align = (self.rev_align if t == REVOLUTE else self.pris_align)[i, j, k].sum()
            geometry = [align]
            if t == REVOLUTE:
                geometry.append(self.centre_distance[i, j].sum())
            geometry.append(self.verticality[i, k].sum())
            onehot = np.bincount(k, minlength=N_AXES).astype(np.float64)
            out.append(np.concatenate([scalars, geometry, onehot, x_sum]))
        return out[0], out[1], out[2]

    def subset(self, rows: NDArray[np.int64], cols: NDArray[np.int64]) -> LatentTerms:
        return LatentTerms(
            self.X[rows],
            self.rev[cols],
            self.pris[cols],
            self.fixed[cols],
            self.rev_align[np.ix_(rows, cols)],
            self.pris_align[np.ix_(rows, cols)],
            self.centre_distance[np.ix_(rows, cols)],
            self.verticality[rows],
        )


Theta = tuple[FloatArray, FloatArray, FloatArray]


def train_latent_ssvm(
    X: FloatArray,
    Psi: FloatArray,
    terms: LatentTerms,
    truth: NDArray[np.int64],
    initial_kind: NDArray[np.int64],
    loss: FloatArray,
    lam: float,
    iterations: int,
    rounds: int,
) -> tuple[FloatArray, Theta]:
    """CCCP for the latent SSVM: ``rounds`` × (impute latent of the truth, SSVM step)."""
    n = len(X)
    rows = np.arange(n)
    W = np.zeros((X.shape[1], Psi.shape[1]))
    theta: Theta = tuple(np.zeros(d) for d in terms.dims)  # type: ignore[assignment]
    psi_truth = Psi[truth]
    truth_kind, truth_axis = initial_kind.copy(), np.zeros(n, dtype=np.int64)
    for round_ in range(rounds):
        if round_ > 0:  # impute h* = argmax_h w·φ(x_i, y_i, h)
            truth_terms = terms.subset(rows, truth)
            _, kinds, axes = truth_terms.scores(theta)
            truth_kind, truth_axis = kinds[rows, rows], axes[rows, rows]
        truth_features = terms.features(rows, truth, truth_kind, truth_axis)
        W_avg = np.zeros_like(W)
        theta_avg = [np.zeros_like(part) for part in theta]
        counted = 0
        t0 = 1.0 / lam
        for t in range(1, iterations + 1):
            latent, kinds, axes = terms.scores(theta)
            worst = np.argmax((X @ W) @ Psi.T + latent + loss, axis=1)
            grad_W = X.T @ (Psi[worst] - psi_truth) / n
            chosen = terms.features(rows, worst, kinds[rows, worst], axes[rows, worst])
            step = 1.0 / (lam * (t + t0))
            W = W * (1.0 - step * lam) - step * grad_W
            theta = tuple(  # type: ignore[assignment]
                part * (1.0 - step * lam) - step * (c - f) / n
                for part, c, f in zip(theta, chosen, truth_features, strict=True)
            )
            if t > iterations // 2:
                W_avg += W
                for index, part in enumerate(theta):
                    theta_avg[index] += part
                counted += 1
        W = W_avg / counted
        theta = tuple(avg / counted for avg in theta_avg)  # type: ignore[assignment]
    return W, theta


@dataclass(frozen=True)
class LSSVMConfig(ModelConfig):
    lambdas: tuple[float, ...] = (1e-2, 1e-1)
    iterations: int = 100
    rounds: int = 3
    trajectory_components: int = 32
    loss_scale: float = 10.0
    inner_folds: int = 3

    def __post_init__(self) -> None:
        if not self.lambdas or not all(math.isfinite(v) and v > 0 for v in self.lambdas):
            raise ConfigError("lambdas must be a non-empty list of positive numbers")
        object.__setattr__(self, "lambdas", tuple(float(v) for v in self.lambdas))
        for name in ("iterations", "rounds", "trajectory_components"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not (math.isfinite(self.loss_scale) and self.loss_scale > 0):
            raise ConfigError(f"loss_scale must be > 0, got {self.loss_scale}")
        if self.inner_folds < 2:
            raise ConfigError(f"inner_folds must be >= 2, got {self.inner_folds}")

    @classmethod
    def quick(cls) -> LSSVMConfig:
        return cls(lambdas=(1e-2,), iterations=40, rounds=2)


@register
class LSSVMKinematicModel(PoolModel):
    name = "lssvm-kinematic"
    title = "LSSVM + kinematic structure"
    config_class = LSSVMConfig

    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__(config)
        self.encoder_: QueryEncoder | None = None
        self.psi_ = np.zeros((0, 0))
        self.W_ = np.zeros((0, 0))
        self.theta_: Theta = (np.zeros(0), np.zeros(0), np.zeros(0))
        self.table_: MotionTable | None = None
        self.chosen_: dict[str, Any] = {}

    def fit(self, train: Dataset) -> LSSVMKinematicModel:
        config = self.config
        assert isinstance(config, LSSVMConfig)
        data = prepare(train)
        self.encoder_, X = QueryEncoder.fit(data)
        Psi = trajectory_vectors(data, config.trajectory_components)
        table = MotionTable.build(data.pool_trajectories)
        geometries = [QueryGeometry.of(t.part.points.xyz) for t in data.tasks]
        terms = LatentTerms.build(X, geometries, table)
        loss = data.consensus_to_pool / config.loss_scale
        initial = table.geometric[data.consensus]

        def train_and_predict(
            lam: float, tr: NDArray[np.int64], te: NDArray[np.int64]
        ) -> NDArray[np.int64]:
            pool = restricted(data, tr)
            truth = np.searchsorted(pool, data.consensus[tr])
            W, theta = train_latent_ssvm(
                X[tr],
                Psi[pool],
                terms.subset(tr, pool),
                truth,
                initial[tr],
                loss[np.ix_(tr, pool)],
                lam,
                config.iterations,
                config.rounds,
            )
            latent, _, _ = terms.subset(te, pool).scores(theta)
            return pool[np.argmax(X[te] @ W @ Psi[pool].T + latent, axis=1)]

        lam, errors = select_by_inner_cv(
            data, list(config.lambdas), train_and_predict, config.inner_folds
        )
        self.chosen_ = {"lambda": lam, "inner_cv_dtw": errors}
        self.W_, self.theta_ = train_latent_ssvm(
            X, Psi, terms, data.consensus, initial, loss, lam, config.iterations, config.rounds
        )
        self.psi_ = Psi
        self.table_ = table
        self.set_pool(data.pool_trajectories, [e.uuid for e in data.pool])
        self.fitted_ = True
        return self

    def _terms(self, points: PointCloud, instruction: str, table: MotionTable) -> LatentTerms:
        assert self.encoder_ is not None
        x = self.encoder_.encode(points, instruction)[None, :]
        return LatentTerms.build(x, [QueryGeometry.of(points.xyz)], table)

    def score_pool(self, points: PointCloud, instruction: str) -> FloatArray:
        assert self.table_ is not None
        terms = self._terms(points, instruction, self.table_)
        latent, _, _ = terms.scores(self.theta_)
        return np.asarray((terms.X @ self.W_) @ self.psi_.T + latent)[0]

    def infer_joint(
        self, points: PointCloud, instruction: str, trajectory: Trajectory
    ) -> KinematicJoint:
        """The learned latent joint: argmax over h of w·φ(p, l, τ, h)."""
        self.check_fitted()
        table = MotionTable.build([trajectory])
        terms = self._terms(points, instruction, table)
        _, kinds, axes = terms.scores(self.theta_)
        kind, k = int(kinds[0, 0]), int(axes[0, 0])
        geometry = QueryGeometry.of(points.xyz)
        fitted = table.revolute_axes[0] if kind == REVOLUTE else table.directions[0]
        axis = fitted if k == 0 or kind == FIXED else geometry.axes[k - 1]
        centre = table.centres[0] if kind == REVOLUTE else operating_segment(trajectory)[0][0]
        return KinematicJoint(
            JOINT_TYPES[kind],
            (float(centre[0]), float(centre[1]), float(centre[2])),
            (float(axis[0]), float(axis[1]), float(axis[2])),
        )

    def get_state(self) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
        state, arrays = super().get_state()
        assert self.encoder_ is not None and self.table_ is not None
        state.update(vocabulary=list(self.encoder_.vocabulary.words), chosen=self.chosen_)
        arrays.update(
            shape_mean=self.encoder_.mean,
            shape_std=self.encoder_.std,
            psi=self.psi_,
            W=self.W_,
            theta_revolute=self.theta_[0],
            theta_prismatic=self.theta_[1],
            theta_fixed=self.theta_[2],
            motion_scalars=self.table_.scalars,
            motion_centres=self.table_.centres,
            motion_revolute_axes=self.table_.revolute_axes,
            motion_directions=self.table_.directions,
            motion_geometric=self.table_.geometric,
        )
        return state, arrays

    def set_state(self, state: dict[str, Any], arrays: dict[str, NDArray[Any]]) -> None:
        super().set_state(state, arrays)
        self.encoder_ = QueryEncoder(
            Vocabulary(tuple(state["vocabulary"])), arrays["shape_mean"], arrays["shape_std"]
        )
        self.psi_ = arrays["psi"]
        self.W_ = arrays["W"]
        self.theta_ = (arrays["theta_revolute"], arrays["theta_prismatic"], arrays["theta_fixed"])
        self.table_ = MotionTable(
            arrays["motion_scalars"],
            arrays["motion_centres"],
            arrays["motion_revolute_axes"],
            arrays["motion_directions"],
            arrays["motion_geometric"],
        )
        self.chosen_ = dict(state["chosen"])
