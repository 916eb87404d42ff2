"""The configuration of ``lssvm-kinematic``: the SSVM's, and the rounds of CCCP."""

from __future__ import annotations

from dataclasses import dataclass

from robobarista_core.learning.base import check_int
from robobarista_core.learning.models.ssvm.configuration import SSVMConfig


@dataclass(frozen=True)
class LSSVMConfig(SSVMConfig):
    """The SSVM's options (the λ grid searched by inner CV by object, subgradient steps,
    trajectory components, loss scale) and ``rounds`` of CCCP, each ``iterations`` steps."""

    lambdas: tuple[float, ...] = (1e-2, 1e-1)
    iterations: int = 100
    rounds: int = 3

    def __post_init__(self) -> None:
        super().__post_init__()
        check_int("rounds", self.rounds)

    @classmethod
    def quick(cls) -> LSSVMConfig:
        return cls(lambdas=(1e-2,), iterations=40, rounds=2)
