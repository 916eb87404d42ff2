"""One source of truth for the constants of the Robobarista paper.

Every result that the library reports carries the configuration it was computed
with (``asdict`` of these dataclasses), so that numbers can be reproduced.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

from robobarista_core.errors import ConfigError

#: Which ground truth an evaluation scores against: ``auto`` the expert demonstration
#: where one exists, else the crowd consensus τ*; ``consensus`` always τ* (as on real
#: crowd data without experts); ``expert`` only tasks with an expert demonstration.
GroundTruthChoice = Literal["auto", "expert", "consensus"]
GROUND_TRUTH_CHOICES: tuple[GroundTruthChoice, ...] = ("auto", "expert", "consensus")


def _require_positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{name} must be a positive finite number, got {value!r}")


@dataclass(frozen=True)
class InterpolationConfig:
    """How a trajectory is made smooth before it is compared.

    Consecutive waypoints of one gripper state are joined by evenly spaced steps
    of at most ``max_step_m`` metres and ``max_step_deg`` degrees.
    """

    max_step_m: float = 0.01
    max_step_deg: float = 5.0

    def __post_init__(self) -> None:
        _require_positive("max_step_m", self.max_step_m)
        _require_positive("max_step_deg", self.max_step_deg)


@dataclass(frozen=True)
class DTWConfig:
    """Parameters of the DTW-MT trajectory distance, with the published values.

    Local cost of two waypoints a, b:
    ``w(a)·w(b)·(d_T/α_T + d_R/α_R)·(1 + β·d_G)`` with ``w(x) = exp(−γ·‖t_x‖)``.
    """

    alpha_t_m: float = 0.0075
    alpha_r_deg: float = 3.75
    beta: float = 1.0
    gamma: float = 4.0
    interpolation: InterpolationConfig = field(default_factory=InterpolationConfig)
    accuracy_threshold: float = 10.0

    def __post_init__(self) -> None:
        _require_positive("alpha_t_m", self.alpha_t_m)
        _require_positive("alpha_r_deg", self.alpha_r_deg)
        _require_positive("accuracy_threshold", self.accuracy_threshold)
        for name in ("beta", "gamma"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")

    @property
    def alpha_r_rad(self) -> float:
        return math.radians(self.alpha_r_deg)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)
