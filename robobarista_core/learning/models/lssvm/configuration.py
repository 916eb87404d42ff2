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
    round ``iterations`` steps (one number: exactly that many). Round 0 is the SSVM
    itself, where CCCP starts (latent weights 0): the latent joint is kept only as far
    as it helps on held-out objects."""

    rounds: tuple[int, ...] = (0, 1, 2, 3)

    def __post_init__(self) -> None:
        super().__post_init__()
        given: object = self.rounds
        if isinstance(given, int) and not isinstance(given, bool):
            given = (given,)  # one number of rounds, as saved before the grid
        require(
            isinstance(given, list | tuple) and len(given) > 0,
            f"rounds must be a non-empty list of integers >= 0, got {given!r}",
        )
        assert isinstance(given, list | tuple)
        for r in given:
            check_int("rounds", r, 0)
        object.__setattr__(self, "rounds", tuple(sorted(set(given))))

    @classmethod
    def quick(cls) -> LSSVMConfig:
        quick = SSVMConfig.quick()
        return cls(lambdas=quick.lambdas, iterations=quick.iterations, rounds=(0, 1, 2))
