"""``lssvm-kinematic``: the model (see the package docstring)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from robobarista_core.dataset.model import Dataset, PointCloud
from robobarista_core.learning.base import ModelConfig, ModelFileError
from robobarista_core.learning.models.lssvm.configuration import LSSVMConfig
from robobarista_core.learning.models.lssvm.kinematics import (
    FIXED,
    JOINT_TYPES,
    REVOLUTE,
    KinematicJoint,
    operating_segment,
)
from robobarista_core.learning.models.lssvm.latent import (
    LatentTerms,
    MotionTable,
    QueryGeometry,
    Theta,
)
from robobarista_core.learning.models.lssvm.training import train_latent_ssvm
from robobarista_core.learning.models.ssvm.modeling import (
    QueryEncoder,
    SSVMModel,
    trajectory_vectors,
)
from robobarista_core.learning.validation import clearly_better, inner_cv_errors
from robobarista_core.trajectory import Trajectory

FloatArray = NDArray[np.float64]


def choose_rounds(
    candidates: list[tuple[float, int]], per_task: FloatArray | None
) -> tuple[float, int]:
    """The best SSVM (0 rounds) by inner-CV DTW-MT, unless latent candidates beat it
    clearly (:func:`clearly_better`, corrected for trying every (λ, rounds) of the
    grid): then the one of those of least inner-CV DTW-MT. A latent round is kept only
    where the held-out tasks say it helps: chosen on the mean alone, or by a margin of
    one standard error, the latent model won the inner CV by a hair and lost on the
    test objects."""
    if per_task is None:
        return candidates[0]
    means = per_task.mean(axis=1)
    ssvms = [c for c, (_, rounds) in enumerate(candidates) if rounds == 0]
    latent = [c for c, (_, rounds) in enumerate(candidates) if rounds > 0]
    if not ssvms:
        return candidates[int(np.argmin(means))]
    best_ssvm = min(ssvms, key=lambda c: means[c])
    if not latent:
        return candidates[best_ssvm]
    clear = [
        c
        for c, ok in zip(latent, clearly_better(per_task[latent], per_task[best_ssvm]), strict=True)
        if ok
    ]
    return candidates[min(clear, key=lambda c: means[c]) if clear else best_ssvm]


class LSSVMKinematicModel(SSVMModel):
    """The SSVM (its query encoder, trajectory vectors and W, saved alike) with latent
    joint weights θ and the motion table of the pool. θ = 0 (no CCCP round chosen) is
    the SSVM exactly."""

    name = "lssvm-kinematic"
    title = "LSSVM + kinematic structure"
    config_class = LSSVMConfig

    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__(config)
        self.theta_: Theta = (np.zeros(0), np.zeros(0), np.zeros(0))
        self.table_: MotionTable | None = None

    def _fit(self, train: Dataset) -> None:
        config = self.config
        assert isinstance(config, LSSVMConfig)
        data = self.training_data(train)
        self.encoder_, X = QueryEncoder.fit(data)
        Psi = trajectory_vectors(data, config.trajectory_components)
        table = MotionTable.build(data.pool_trajectories)
        geometries = [QueryGeometry.of(t.part.points.xyz) for t in data.tasks]
        terms = LatentTerms.build(X, geometries, table)
        loss = data.consensus_to_pool / config.loss_scale
        initial = table.geometric[data.consensus]
        deepest = max(config.rounds)
        # (λ, rounds) pairs, each λ's round 0 first; without an inner CV (too few
        # objects) the first, an SSVM.
        candidates = [(lam, r) for lam in config.lambdas for r in config.rounds]
        solved: dict[tuple[float, bytes], list[tuple[FloatArray, Theta]]] = {}

        def train_and_predict(
            candidate: tuple[float, int], tr: NDArray[np.int64], te: NDArray[np.int64]
        ) -> NDArray[np.int64]:
            lam, rounds = candidate
            pool = data.pool_of(tr)
            key = (lam, tr.tobytes())
            if key not in solved:  # one CCCP run per (λ, split) gives every round count
                truth = np.searchsorted(pool, data.consensus[tr])
                solved[key] = train_latent_ssvm(
                    X[tr],
                    Psi[pool],
                    terms.subset(tr, pool),
                    truth,
                    initial[tr],
                    loss[np.ix_(tr, pool)],
                    lam,
                    config.iterations,
                    deepest,
                )
            W, theta = solved[key][rounds]
            latent, _, _ = terms.subset(te, pool).scores(theta)
            return pool[np.argmax(X[te] @ W @ Psi[pool].T + latent, axis=1)]

        per_task = inner_cv_errors(data, candidates, train_and_predict, config.inner_folds)
        solved.clear()
        lam, rounds = choose_rounds(candidates, per_task)
        self.chosen_ = {
            "lambda": lam,
            "rounds": rounds,
            "candidates": [[c_lam, c_rounds] for c_lam, c_rounds in candidates],
            "inner_cv_dtw": [] if per_task is None else per_task.mean(axis=1).tolist(),
        }
        self.W_, self.theta_ = train_latent_ssvm(
            X, Psi, terms, data.consensus, initial, loss, lam, config.iterations, rounds
        )[-1]
        self.psi_ = Psi
        self.table_ = table
        self.set_pool(data.pool_trajectories, [e.uuid for e in data.pool])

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
        assert self.table_ is not None
        arrays.update(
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
        try:
            self.theta_ = (
                arrays["theta_revolute"],
                arrays["theta_prismatic"],
                arrays["theta_fixed"],
            )
            self.table_ = MotionTable(
                arrays["motion_scalars"],
                arrays["motion_centres"],
                arrays["motion_revolute_axes"],
                arrays["motion_directions"],
                arrays["motion_geometric"],
            )
        except KeyError as error:
            raise ModelFileError(f"{self.name}: saved state is incomplete ({error})") from None
