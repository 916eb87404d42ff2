"""The configuration of ``lssvm-kinematic``: the SSVM's, and the rounds of CCCP."""

from __future__ import annotations

from dataclasses import dataclass

from robobarista_core.learning.base import check_int, require
from robobarista_core.learning.models.ssvm.configuration import SSVMConfig


@dataclass(frozen=True)
class LSSVMConfig(SSVMConfig):
    """The SSVM's options with the SSVM's values (the λ grid searched by inner CV by
    object, subgradient steps per solve, trajectory components, loss scale), and
    ``rounds``: the numbers of CCCP rounds searched with λ by the same inner CV, each
    round ``iterations`` steps. Round 0 is the SSVM itself, where CCCP starts (latent
    weights 0): the latent joint is kept only as far as it helps on held-out objects."""

    rounds: tuple[int, ...] = (0, 1, 2, 3)

    def __post_init__(self) -> None:
        super().__post_init__()
        rounds = self.rounds
        require(
            isinstance(rounds, list | tuple) and len(rounds) > 0,
            f"rounds must be a non-empty list of integers >= 0, got {rounds!r}",
        )
        for r in rounds:
            check_int("rounds", r, 0)
        object.__setattr__(self, "rounds", tuple(sorted(set(rounds))))

    @classmethod
    def quick(cls) -> LSSVMConfig:
        quick = SSVMConfig.quick()
        return cls(lambdas=quick.lambdas, iterations=quick.iterations, rounds=(0, 1, 2))
