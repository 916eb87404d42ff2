"""The structured SVM solver shared by ``ssvm`` and ``lssvm-kinematic``.

Hand-written (see the package docstring): a Pegasos-style subgradient method in the
primal, and the bilinear SSVM's loss-augmented subgradient.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def pegasos(
    params: Sequence[FloatArray],
    subgradient: Callable[[list[FloatArray]], list[FloatArray]],
    lam: float,
    iterations: int,
) -> list[FloatArray]:
    """Minimise λ/2‖w‖² + R(w) over the parameter arrays ``params`` (their start).

    ``subgradient(w)`` returns a subgradient of R at w, one array per parameter.
    Steps 1/(λ(t + t₀)) with t₀ = 1/λ (the first ≈ 1); the result is the average of
    the iterates of the second half.
    """
    current = [np.array(p, dtype=np.float64) for p in params]
    average = [np.zeros_like(p) for p in current]
    counted = 0
    t0 = 1.0 / lam
    for t in range(1, iterations + 1):
        gradients = subgradient(current)
        step = 1.0 / (lam * (t + t0))
        current = [
            p * (1.0 - step * lam) - step * g for p, g in zip(current, gradients, strict=True)
        ]
        if t > iterations // 2:
            for k, p in enumerate(current):
                average[k] += p
            counted += 1
    return [total / max(counted, 1) for total in average]


def train_bilinear_ssvm(
    X: FloatArray,
    Psi: FloatArray,
    truth: NDArray[np.int64],
    loss: FloatArray,
    lam: float,
    iterations: int,
) -> FloatArray:
    """W (dx, dψ) minimising λ/2‖W‖² + mean_i max_j [Δ_ij + x_iᵀWψ_j] − x_iᵀWψ_{y_i}.

    ``loss`` (n, P) is Δ, already scaled; ``truth`` (n,) the pool index of each y_i.
    """
    n = len(X)
    psi_truth = Psi[truth]

    def subgradient(params: list[FloatArray]) -> list[FloatArray]:
        (W,) = params
        worst = np.argmax((X @ W) @ Psi.T + loss, axis=1)
        return [X.T @ (Psi[worst] - psi_truth) / n]

    (W,) = pegasos([np.zeros((X.shape[1], Psi.shape[1]))], subgradient, lam, iterations)
    return W
