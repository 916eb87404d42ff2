"""The two-finger parallel gripper, once: its shape, and its finger gap per gripper state.

The simulator builds its MuJoCo bodies from these boxes and the viewer draws the same
ones, so what is seen is what is simulated. The gripper frame is a trajectory
waypoint's: the origin is the *tool point* between the finger pads (the PR2's tool
frame, which the Robobarista demonstrations were recorded for), +z the approach
direction (the fingers point along +z), x the closing axis; the fingertips reach
:data:`FINGERTIP_REACH_M` beyond the tool point, the palm lies behind it.
"""

from __future__ import annotations

from dataclasses import dataclass

from robobarista_core.trajectory import GripperState

#: How far (m) the fingertips reach beyond the tool point, along the approach (+z).
FINGERTIP_REACH_M = 0.006
#: Each finger (m): thickness along the closing axis, width, length along z.
FINGER_THICK_M = 0.012
FINGER_WIDE_M = 0.022
FINGER_LONG_M = 0.06
#: The largest gap between the fingers' inner faces (m): fully open.
MAX_GAP_M = 0.085

#: The finger gap (m, between the inner faces) each gripper state commands. ``closed``
#: and ``holding`` both close the fingers: closed fingers meet (a push with the
#: fingertips); holding fingers stop on what they hold, with the grip force of the
#: finger actuators.
GAP_M: dict[GripperState, float] = {
    GripperState.OPEN: 0.08,
    GripperState.CLOSED: 0.0,
    GripperState.HOLDING: 0.0,
}


@dataclass(frozen=True)
class GripperBox:
    """One box of the gripper: ``centre`` (3,) m in the gripper frame at gap 0, ``half`` (3,)
    half extents (m); ``finger`` is +1 or −1 for a finger (it moves by ±gap/2 along x),
    0 for the palm."""

    name: str
    centre: tuple[float, float, float]
    half: tuple[float, float, float]
    finger: int


def _finger(side: int) -> GripperBox:
    tip = FINGERTIP_REACH_M
    return GripperBox(
        "finger_left" if side > 0 else "finger_right",
        (side * FINGER_THICK_M / 2, 0.0, tip - FINGER_LONG_M / 2),
        (FINGER_THICK_M / 2, FINGER_WIDE_M / 2, FINGER_LONG_M / 2),
        side,
    )


_BACK = FINGERTIP_REACH_M - FINGER_LONG_M  # where the fingers end, behind the tool point

#: The palm (rail, palm and wrist, as boxes) and the two fingers.
BOXES: tuple[GripperBox, ...] = (
    GripperBox("rail", (0.0, 0.0, _BACK - 0.006), (0.0575, 0.015, 0.006), 0),
    GripperBox("palm", (0.0, 0.0, _BACK - 0.012 - 0.025), (0.05, 0.0225, 0.025), 0),
    GripperBox("wrist", (0.0, 0.0, _BACK - 0.062 - 0.025), (0.02, 0.02, 0.025), 0),
    _finger(1),
    _finger(-1),
)


def gap_of(state: GripperState | int) -> float:
    """The finger gap (m) that ``state`` commands."""
    return GAP_M[GripperState(int(state))]
