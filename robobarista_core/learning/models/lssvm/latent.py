"""The latent joint feature map of ``lssvm-kinematic``: per query, pool trajectory,
joint type and axis candidate, how well the trajectory's motion fits that joint."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from robobarista_core.learning.models.common.shape_features import downsample
from robobarista_core.learning.models.lssvm.kinematics import (
    FIXED,
    PRISMATIC,
    REVOLUTE,
    canonical_axis,
    fit_motion,
    geometric_type,
)
from robobarista_core.trajectory import Trajectory

FloatArray = NDArray[np.float64]
#: Axis candidates: the fitted axis, 3 principal directions of p, part-frame x, y, z.
N_AXES = 7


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
        principal = np.array([canonical_axis(v) for v in vectors[:, ::-1].T])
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
