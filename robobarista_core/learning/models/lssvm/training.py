"""CCCP for the latent structured SVM (Yu & Joachims 2009), on the shared SSVM solver.

Hand-written, as the SSVM's (see ``ssvm``): CCCP starts from the SSVM's solution
(:func:`~robobarista_core.learning.models.ssvm.training.train_bilinear_ssvm`, latent
weights 0); each round imputes the latent joint of every ground truth, then runs
:func:`~robobarista_core.learning.models.ssvm.training.pegasos` from the last round's
weights with loss-augmented inference over pool × latent joints.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from robobarista_core.learning.models.lssvm.latent import LatentTerms, Theta
from robobarista_core.learning.models.ssvm.training import pegasos, train_bilinear_ssvm

FloatArray = NDArray[np.float64]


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
) -> list[tuple[FloatArray, Theta]]:
    """W (dx, dψ) and the latent weights per joint type after each of 0..``rounds``
    rounds of CCCP. Round 0 is the SSVM (its W, latent weights 0), where CCCP starts.

    The first round imputes each truth's joint type as ``initial_kind`` (the geometric
    fit; the SSVM's latent weights 0 would tie every joint), later rounds by
    h* = argmax_h w·φ(x_i, y_i, h) under the last round's weights.
    """
    n = len(X)
    rows = np.arange(n)
    W = train_bilinear_ssvm(X, Psi, truth, loss, lam, iterations)
    params = [W] + [np.zeros(d) for d in terms.dims]
    solutions = [(params[0], _theta(params))]
    psi_truth = Psi[truth]
    truth_kind, truth_axis = initial_kind.copy(), np.zeros(n, dtype=np.int64)
    for round_ in range(rounds):
        if round_ > 0:  # impute h* = argmax_h w·φ(x_i, y_i, h)
            _, kinds, axes = terms.subset(rows, truth).scores(_theta(params))
            truth_kind, truth_axis = kinds[rows, rows], axes[rows, rows]
        truth_features = terms.features(rows, truth, truth_kind, truth_axis)
        subgradient = _subgradient(X, Psi, terms, psi_truth, loss, truth_features)
        params = pegasos(params, subgradient, lam, iterations)
        solutions.append((params[0], _theta(params)))
    return solutions


def _subgradient(
    X: FloatArray,
    Psi: FloatArray,
    terms: LatentTerms,
    psi_truth: FloatArray,
    loss: FloatArray,
    truth_features: tuple[FloatArray, FloatArray, FloatArray],
) -> Callable[[list[FloatArray]], list[FloatArray]]:
    """The subgradient of the latent SSVM's risk, the truths' latent joints imputed:
    loss-augmented inference over pool × latent joints."""
    n = len(X)
    rows = np.arange(n)

    def subgradient(current: list[FloatArray]) -> list[FloatArray]:
        W = current[0]
        latent, kinds, axes = terms.scores(_theta(current))
        worst = np.argmax((X @ W) @ Psi.T + latent + loss, axis=1)
        chosen = terms.features(rows, worst, kinds[rows, worst], axes[rows, worst])
        return [X.T @ (Psi[worst] - psi_truth) / n] + [
            (c - f) / n for c, f in zip(chosen, truth_features, strict=True)
        ]

    return subgradient


def _theta(params: list[FloatArray]) -> Theta:
    return params[1], params[2], params[3]
