"""The configuration of ``ensemble``."""

from __future__ import annotations

from dataclasses import dataclass

from robobarista_core.learning.base import ModelConfig, check_int, require


@dataclass(frozen=True)
class EnsembleConfig(ModelConfig):
    """``members``: registry names of the voting models (each with its default
    configuration, the ensemble's ``seed``, features and DTW-MT settings);
    ``top_k``: proposals per member."""

    members: tuple[str, ...] = ("ours", "dme", "ssvm")
    top_k: int = 1
    #: "default": each member with its default configuration; "quick": its quick one.
    member_budget: str = "default"

    @classmethod
    def quick(cls) -> EnsembleConfig:
        return cls(member_budget="quick")

    def __post_init__(self) -> None:
        from robobarista_core.learning.registry import MODELS

        super().__post_init__()
        object.__setattr__(self, "members", tuple(str(m) for m in self.members))
        require(len(self.members) >= 2, "an ensemble needs at least two members")
        unknown = [m for m in self.members if m not in MODELS or m == "ensemble"]
        require(not unknown, f"unknown ensemble members {unknown}; known: {', '.join(MODELS)}")
        require(len(set(self.members)) == len(self.members), "ensemble members must differ")
        check_int("top_k", self.top_k)
        require(
            self.member_budget in ("default", "quick"),
            f"member_budget must be 'default' or 'quick', got {self.member_budget!r}",
        )
