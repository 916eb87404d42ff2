"""Shared test vectors: the Python interpolation, for the TypeScript port to equal.

``build()`` gives a deterministic set of cases (random trajectories with gripper
changes, one waypoint, identical consecutive poses, rotations near 180°, quaternion
sign flips, off-unit quaternions, a non-default configuration) with what
:func:`~robobarista_core.interpolation.smooth` and
:func:`~robobarista_core.interpolation.normalize_length` give for each, and the
errors Python raises on bad input. ``webapp/tests/interpolation.test.ts`` checks the
TypeScript port against the committed JSON; ``test_parity_vectors.py`` checks that the
committed JSON is what Python gives today.

    python -m tests.webapp.parity_vectors webapp/tests/vectors/interpolation.json
"""

from __future__ import annotations

import json
import math
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from robobarista_core import rotations
from robobarista_core.config import InterpolationConfig
from robobarista_core.errors import RobobaristaError
from robobarista_core.interpolation import minimum_normalized_length, normalize_length, smooth
from robobarista_core.trajectory import GripperState, Trajectory, Waypoint

COMMAND = "python -m tests.webapp.parity_vectors webapp/tests/vectors/interpolation.json"
DEFAULT_PATH = Path(__file__).resolve().parents[2] / "webapp" / "tests" / "vectors"
DEFAULT_FILE = DEFAULT_PATH / "interpolation.json"
SEED = 20240611
_ARRAY = re.compile(
    r"\[\n\s*((?:[-+0-9.eE]+|\"[A-Za-z-]+\")(?:,\n\s*(?:[-+0-9.eE]+|\"[A-Za-z-]+\"))*)\n\s*\]"
)
_WAYPOINT = re.compile(r"\{\n\s*\"gripper\"[^{}]*\}")
#: normalize_length sizes tried on every case (those below its minimum are skipped).
LENGTHS = (1, 2, 3, 5, 8, 13, 30)

JsonWaypoint = dict[str, Any]
Pose = tuple[list[float], list[float]]


def _name(state: GripperState) -> str:
    return {GripperState.OPEN: "open", GripperState.CLOSED: "closed"}.get(state, "holding")


def _waypoint_json(gripper: str, translation: ArrayLike, rotation: ArrayLike) -> JsonWaypoint:
    return {
        "gripper": gripper,
        "translation": [float(v) for v in np.asarray(translation, dtype=np.float64).tolist()],
        "rotation": [float(v) for v in np.asarray(rotation, dtype=np.float64).tolist()],
    }


def _trajectory_json(trajectory: Trajectory) -> list[JsonWaypoint]:
    return [_waypoint_json(_name(w.gripper), w.translation, w.rotation) for w in trajectory]


def _to_trajectory(waypoints: Sequence[JsonWaypoint]) -> Trajectory:
    """What the server does with submitted waypoints: ``Trajectory.from_waypoints``."""
    return Trajectory.from_waypoints(
        Waypoint.make(w["gripper"], w["translation"], w["rotation"]) for w in waypoints
    )


def _config_json(config: InterpolationConfig | None) -> dict[str, float] | None:
    if config is None:
        return None
    return {"max_step_m": config.max_step_m, "max_step_deg": config.max_step_deg}


def _case(
    name: str, waypoints: list[JsonWaypoint], config: InterpolationConfig | None = None
) -> dict[str, Any]:
    trajectory = _to_trajectory(waypoints)
    minimum = minimum_normalized_length(trajectory)
    lengths = sorted({*(n for n in LENGTHS if n >= minimum), minimum, minimum + 1})
    return {
        "name": name,
        "config": _config_json(config),
        "waypoints": waypoints,
        "smooth": _trajectory_json(smooth(trajectory, config)),
        "minimum_length": minimum,
        "normalized": [
            {
                "length": n,
                "waypoints": _trajectory_json(normalize_length(trajectory, n, config)),
            }
            for n in lengths
        ],
    }


def _axis_angle(axis: Sequence[float], degrees: float) -> list[float]:
    return [float(v) for v in rotations.from_axis_angle(axis, math.radians(degrees))]


def _random_unit(rng: np.random.Generator) -> list[float]:
    q = rng.normal(size=4)
    return [float(v) for v in q / np.linalg.norm(q)]


def _random_trajectory(rng: np.random.Generator, n: int) -> list[JsonWaypoint]:
    """Key waypoints as an editor sends them: a gripper change may come with a move."""
    states = ["open", "closed", "holding"]
    gripper = str(rng.choice(states))
    t = rng.uniform(-0.15, 0.15, size=3)
    q = np.asarray(_random_unit(rng))
    out = [_waypoint_json(gripper, t, q)]
    for _ in range(n - 1):
        if rng.random() < 0.35:
            gripper = str(rng.choice([s for s in states if s != gripper]))
        if rng.random() < 0.15:  # the editor's explicit "change here": the pose is held
            out.append(_waypoint_json(gripper, t, q))
            continue
        t = np.clip(t + rng.normal(scale=0.05, size=3), -0.3, 0.3)
        turn = rotations.from_axis_angle(rng.normal(size=3), math.radians(rng.uniform(0, 70)))
        q = rotations.multiply(turn, q)
        if rng.random() < 0.2:
            q = -q  # the same rotation, the other sign
        out.append(_waypoint_json(gripper, t, q))
    return out


def cases() -> list[dict[str, Any]]:
    rng = np.random.default_rng(SEED)
    identity = [0.0, 0.0, 0.0, 1.0]
    z90 = _axis_angle([0, 0, 1], 90)
    out = [
        _case("single waypoint", [_waypoint_json("open", [0.01, -0.02, 0.03], z90)]),
        _case(
            "identical consecutive poses",
            [_waypoint_json("open", [0.0, 0.0, 0.1], identity)] * 3
            + [_waypoint_json("open", [0.05, 0.0, 0.1], identity)],
        ),
        _case(
            "only identical poses, gripper changes",
            [
                _waypoint_json("open", [0.02, 0.0, 0.0], z90),
                _waypoint_json("closed", [0.02, 0.0, 0.0], z90),
                _waypoint_json("closed", [0.02, 0.0, 0.0], z90),
                _waypoint_json("open", [0.02, 0.0, 0.0], z90),
            ],
        ),
        _case(
            "straight line of exactly five steps",
            [
                _waypoint_json("open", [0.0, 0.0, 0.0], identity),
                _waypoint_json("open", [0.05, 0.0, 0.0], identity),
            ],
        ),
        _case(
            "gripper change with a move (the held pose is inserted)",
            [
                _waypoint_json("open", [0.1, 0.0, 0.05], identity),
                _waypoint_json("open", [0.0, 0.0, 0.05], identity),
                _waypoint_json("closed", [0.0, 0.0, 0.0], z90),
                _waypoint_json("holding", [0.0, 0.1, 0.0], z90),
                _waypoint_json("open", [0.0, 0.1, 0.1], identity),
            ],
        ),
    ]
    for degrees in (170.0, 179.0, 179.9, 180.0, 180.1, 181.0, 190.0):
        out.append(
            _case(
                f"rotation of {degrees} degrees",
                [
                    _waypoint_json("open", [0.0, 0.0, 0.0], identity),
                    _waypoint_json("open", [0.0, 0.01, 0.0], _axis_angle([1, 2, 3], degrees)),
                ],
            )
        )
    q = _axis_angle([0, 1, 0], 30)
    minus_q = [-v for v in q]
    out += [
        _case(
            "quaternion sign flip, same rotation",
            [
                _waypoint_json("open", [0.0, 0.0, 0.0], q),
                _waypoint_json("open", [0.0, 0.0, 0.0], minus_q),
                _waypoint_json("open", [0.03, 0.0, 0.0], q),
            ],
        ),
        _case(
            "quaternion sign flip with a turn",
            [
                _waypoint_json("closed", [0.0, 0.0, 0.0], q),
                _waypoint_json(
                    "closed", [0.0, 0.02, 0.0], [-v for v in _axis_angle([0, 1, 0], 75)]
                ),
            ],
        ),
        _case(
            "tiny rotation (lerp branch of slerp)",
            [
                _waypoint_json("open", [0.0, 0.0, 0.0], identity),
                _waypoint_json("open", [0.0, 0.0, 0.001], _axis_angle([1, 0, 0], 1.5)),
            ],
        ),
        _case(
            "quaternions slightly off unit norm",
            [
                _waypoint_json("open", [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.005]),
                _waypoint_json("open", [0.04, 0.0, 0.0], [0.0, 0.0, 0.3, 0.96]),
                _waypoint_json("open", [0.04, 0.0, 0.0], [0.0, 0.0, 0.0, 0.999999]),
            ],
        ),
        _case(
            "coarser configuration",
            [
                _waypoint_json("open", [0.0, 0.0, 0.0], identity),
                _waypoint_json("open", [0.1, 0.05, 0.0], z90),
                _waypoint_json("closed", [0.1, 0.05, 0.0], z90),
                _waypoint_json("closed", [0.1, 0.05, -0.08], identity),
            ],
            InterpolationConfig(max_step_m=0.02, max_step_deg=10.0),
        ),
        _case(
            "many segments, long and short",
            [
                _waypoint_json(g, [0.01 * k, 0.002 * k * k, 0.0], _axis_angle([0, 0, 1], 8.0 * k))
                for k, g in enumerate(["open"] * 12 + ["closed"] * 2 + ["open"] * 3)
            ],
        ),
    ]
    for k in range(24):
        out.append(_case(f"random {k}", _random_trajectory(rng, int(rng.integers(2, 9)))))
    return out


def _error(name: str, run: Callable[[], object], match: str, **inputs: Any) -> dict[str, Any]:
    try:
        run()
    except RobobaristaError as error:
        message = str(error)
        if match not in message:
            raise AssertionError(
                f"{name}: {match!r} is not in Python's message {message!r}"
            ) from None
        return {
            "name": name,
            **inputs,
            "error": type(error).__name__,
            "message": message,
            "match": match,
        }
    raise AssertionError(f"{name}: Python raised no error")


def _json_number(value: float) -> float | str:
    """JSON has no NaN or infinity: those are written as the strings "NaN", "Infinity"."""
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "Infinity" if value > 0 else "-Infinity"
    return value


def errors() -> list[dict[str, Any]]:
    ok = [_waypoint_json("open", [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])]
    moving = [
        *ok,
        _waypoint_json("open", [0.05, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]),
        _waypoint_json("closed", [0.05, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]),
        _waypoint_json("closed", [0.05, 0.05, 0.0], [0.0, 0.0, 0.0, 1.0]),
    ]

    def smooth_of(waypoints: list[JsonWaypoint], config: InterpolationConfig | None = None) -> Any:
        return lambda: smooth(_to_trajectory(waypoints), config)

    def smooth_error(name: str, waypoints: list[JsonWaypoint], match: str) -> dict[str, Any]:
        encoded = [
            {
                "gripper": w["gripper"],
                "translation": [_json_number(v) for v in w["translation"]],
                "rotation": [_json_number(v) for v in w["rotation"]],
            }
            for w in waypoints
        ]
        return _error(name, smooth_of(waypoints), match, op="smooth", waypoints=encoded)

    def bad(**changes: Any) -> list[JsonWaypoint]:
        return [*moving[:2], {**moving[2], **changes}, moving[3]]

    out = [
        smooth_error("no waypoints", [], "at least one waypoint"),
        smooth_error("NaN in a translation", bad(translation=[0.05, math.nan, 0.0]), "non-finite"),
        smooth_error("infinite rotation", bad(rotation=[0.0, 0.0, math.inf, 1.0]), "non-finite"),
        smooth_error("quaternion of norm 2", bad(rotation=[0.0, 0.0, 0.0, 2.0]), "norm 2.0000"),
        smooth_error("zero quaternion", bad(rotation=[0.0, 0.0, 0.0, 0.0]), "norm 0.0000"),
        smooth_error(
            "quaternion just outside the tolerance",
            bad(rotation=[0.0, 0.0, 0.0, 1.0101]),
            "norm 1.0101",
        ),
        smooth_error("unknown gripper state", bad(gripper="ajar"), "unknown gripper state 'ajar'"),
    ]
    for length in (0, 1, 3):
        out.append(
            _error(
                f"normalize_length to {length}, below the minimum of 4",
                lambda n=length: normalize_length(_to_trajectory(moving), n),  # type: ignore[misc]
                f"cannot normalise to {length} waypoints: this trajectory needs at least 4",
                op="normalize_length",
                waypoints=moving,
                length=length,
            )
        )
    for field, value in (("max_step_m", 0.0), ("max_step_deg", -5.0), ("max_step_m", math.inf)):
        config = {"max_step_m": 0.01, "max_step_deg": 5.0, field: value}
        out.append(
            _error(
                f"configuration with {field} = {value}",
                lambda c=config: InterpolationConfig(**c),  # type: ignore[misc]
                f"{field} must be a positive finite number",
                op="config",
                config={k: _json_number(v) for k, v in config.items()},
            )
        )
    return out


def build() -> dict[str, Any]:
    """The whole set of vectors, as committed in ``webapp/tests/vectors/interpolation.json``."""
    return {
        "about": "Python's robobarista_core.interpolation on these inputs; regenerate: " + COMMAND,
        "default_config": _config_json(InterpolationConfig()),
        "cases": cases(),
        "errors": errors(),
    }


def dumps(vectors: dict[str, Any]) -> str:
    """Indented JSON with each waypoint on one line, so that a diff shows which one moved."""
    text = json.dumps(vectors, indent=1, allow_nan=False)
    text = _ARRAY.sub(
        lambda m: "[" + ", ".join(m.group(1).split(",\n")).replace(" ", "") + "]", text
    )
    return _WAYPOINT.sub(lambda m: " ".join(m.group(0).split()), text) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) > 1:
        print(f"usage: {COMMAND}", file=sys.stderr)
        return 2
    out = Path(args[0]) if args else DEFAULT_FILE
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(dumps(build()))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
