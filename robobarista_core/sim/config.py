"""The simulator's settings, in one place (reported with every simulated result)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from robobarista_core.errors import ConfigError

#: A task succeeds when the part's joint ends at least this fraction of the way from
#: the operation's ``from`` to its ``to``.
SUCCESS_FRACTION = 0.6


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{name} must be a positive finite number, got {value!r}")


@dataclass(frozen=True)
class SimConfig:
    """How a trajectory is executed and judged. Lengths in metres, times in seconds.

    Execution: the smooth trajectory is followed at most ``speed_m_s`` and
    ``speed_deg_s``; at a change of gripper state the pose is held for
    ``gripper_dwell_s`` while the fingers move; after the last waypoint the simulation
    runs ``settle_s`` more.

    Judgement: success when the joint ends at least ``success_fraction`` of the way
    through the operation (a press counts its deepest point: it springs back) and the
    gripper was never blocked by the body or the support by more than
    ``collision_m`` (how far the commanded pose ran ahead of the gripper while it
    touched them: the trajectory would drive the gripper into the appliance; the
    execution stops there).
    ``touched_fraction`` of the operation is the least motion that counts as having
    moved the part at all.
    """

    timestep_s: float = 0.004
    #: Time constant of contacts and of the gripper's weld to its mocap body (s); MuJoCo
    #: needs at least two time steps.
    contact_timeconst_s: float = 0.008
    weld_timeconst_s: float = 0.008
    speed_m_s: float = 0.25
    speed_deg_s: float = 120.0
    gripper_dwell_s: float = 0.25
    settle_s: float = 0.25
    success_fraction: float = SUCCESS_FRACTION
    collision_m: float = 0.02
    touched_fraction: float = 0.05
    #: Finger actuators: stiffness (N/m) and the grip force limit (N) of each finger.
    finger_kp: float = 1500.0
    grip_force_n: float = 40.0
    #: Friction coefficient of the fingers and the appliance (sliding).
    friction: float = 1.0
    #: Joint damping: revolute (N·m·s/rad), prismatic and press (N·s/m).
    revolute_damping: float = 0.02
    slide_damping: float = 2.0
    #: Static friction of a joint, which keeps a part where it was left (N·m or N).
    revolute_frictionloss: float = 0.02
    slide_frictionloss: float = 0.5
    #: The spring of a press joint (N/m): it returns to rest when released.
    press_stiffness: float = 300.0
    #: Density of the parts (kg/m³), from which their masses follow.
    part_density: float = 400.0
    #: Frames per second kept for replays and videos.
    record_fps: float = 30.0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            _positive(name, float(value))
        if not 0 < self.success_fraction <= 1:
            raise ConfigError(f"success_fraction must lie in (0, 1], got {self.success_fraction}")
        if self.contact_timeconst_s < 2 * self.timestep_s:
            raise ConfigError("contact_timeconst_s must be at least two time steps")
        if not 0 < self.touched_fraction < self.success_fraction:
            raise ConfigError("touched_fraction must lie between 0 and success_fraction")

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)
