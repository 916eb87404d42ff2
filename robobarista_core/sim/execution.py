"""Executing a trajectory on an appliance in MuJoCo, and judging whether it operated the part.

The part-frame trajectory is placed in the world by the part's pose, made smooth
(:func:`robobarista_core.interpolation.smooth`: ≤ 1 cm and ≤ 5° between waypoints,
never across a change of gripper state), and followed by the mocap body that carries
the gripper, at a bounded speed (:class:`~robobarista_core.sim.config.SimConfig`).
A change of gripper state happens at its pose: the pose is held while the fingers
move. The part starts at the operation's ``from`` (the scans show parts at rest, so
a reverse task such as closing a lid starts with the lid open).

**Success**: the part's joint ends at least ``success_fraction`` of the way from
``from`` to ``to`` (a press counts the deepest point it reached, since it springs
back when released) and the gripper was never blocked by the body or the support
(see :class:`SimConfig`). A collision ends the execution where it happens, as a
force-limited arm's controller would stop: the displacement reported is the part's
there. A failure has one reason, checked in this order:
``collision``; ``missed the part`` (the gripper never touched it); ``wrong
direction`` (it barely moved, and the gripper drove it backwards or against the
joint's limit on the ``from`` side); ``not enough travel``.

Everything is deterministic: the same trajectory on the same object gives the same
result, to the bit.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robobarista_core import rotations
from robobarista_core.dataset.appliance import PartOperation
from robobarista_core.dataset.model import ObjectRecord, TaskKey
from robobarista_core.interpolation import smooth
from robobarista_core.sim.config import SimConfig
from robobarista_core.sim.gripper import BOXES, GAP_M
from robobarista_core.sim.model import SimAppliance, SimulationError, build_mjcf, sim_appliance
from robobarista_core.trajectory import GripperState, Trajectory

F = NDArray[np.float64]


class FailureReason(enum.StrEnum):
    """Why a simulated execution did not operate the part."""

    COLLISION = "collision"
    MISSED_PART = "missed the part"
    WRONG_DIRECTION = "wrong direction"
    NOT_ENOUGH_TRAVEL = "not enough travel"


@dataclass(frozen=True)
class SimFrame:
    """One recorded instant: ``time`` (s), the gripper's ``position`` (3,) and ``rotation``
    (4,) (x, y, z, w) in the world, its finger ``gap`` (m), its commanded ``state``, and
    every part's joint value (rad or m) by part id."""

    time: float
    position: tuple[float, float, float]
    rotation: tuple[float, float, float, float]
    gap: float
    state: GripperState
    joints: dict[str, float]


@dataclass(frozen=True)
class SimResult:
    """The outcome of one execution.

    ``displacement`` is how far the joint moved in the operation's direction (rad or
    m; negative: backwards), final or, for a press, deepest; ``fraction`` is it over
    the operation's span; ``blocked_m`` the most the commanded pose ran ahead of the
    gripper while it touched the body or support.
    """

    success: bool
    reason: FailureReason | None
    fraction: float
    displacement: float
    q_final: float
    touched: bool
    blocked_m: float
    seconds: float
    steps: int
    frames: tuple[SimFrame, ...] = field(default=(), repr=False)

    def to_json(self) -> dict[str, Any]:
        return {
            "success": bool(self.success),
            "reason": None if self.reason is None else str(self.reason),
            "fraction": self.fraction,
            "displacement": self.displacement,
            "q_final": self.q_final,
            "touched": bool(self.touched),
            "blocked_m": float(self.blocked_m),
            "seconds": self.seconds,
        }


@dataclass(frozen=True)
class Schedule:
    """The mocap's path in time: knot ``times`` (K,) s, ``positions`` (K, 3) m,
    ``rotations`` (K, 4) (x, y, z, w), and the gripper ``states`` (K,) commanded on the
    way to each knot."""

    times: F
    positions: F
    rotations: F
    states: NDArray[np.int8]

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def at(self, t: F) -> tuple[F, F, NDArray[np.int8]]:
        """Positions (T, 3), rotations (T, 4) and commanded states (T,) at times ``t`` (T,)."""
        k = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 2)
        span = self.times[k + 1] - self.times[k]
        f = np.clip((t - self.times[k]) / np.where(span > 0, span, 1.0), 0.0, 1.0)[:, None]
        p = self.positions[k] + f * (self.positions[k + 1] - self.positions[k])
        a, b = self.rotations[k], self.rotations[k + 1]
        b = np.where(np.sum(a * b, axis=1, keepdims=True) < 0, -b, b)
        # Normalised lerp: the smooth trajectory's steps are ≤ 5°, where it equals slerp
        # to 1e-4 rad.
        q = a + f * (b - a)
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        return p, q, self.states[k + 1]


def schedule(world: Trajectory, config: SimConfig) -> Schedule:
    """The timed path of a world-frame trajectory: smooth, then at most the config's
    speeds; a dwell at the start and at each change of gripper state."""
    path = smooth(world)
    t, q, g = path.translations, path.rotations, path.gripper
    distance = np.linalg.norm(np.diff(t, axis=0), axis=1)
    angle = rotations.angle_between(q[:-1], q[1:])
    moving = np.maximum(distance / config.speed_m_s, angle / math.radians(config.speed_deg_s))
    durations = np.where(g[1:] != g[:-1], config.gripper_dwell_s, moving)
    times = np.concatenate(
        [[0.0, config.gripper_dwell_s], config.gripper_dwell_s + np.cumsum(durations)]
    )
    positions = np.concatenate([t[:1], t])
    quats = np.concatenate([q[:1], q])
    states = np.concatenate([g[:1], g]).astype(np.int8)
    end = times[-1] + config.settle_s
    return Schedule(
        np.concatenate([times, [end]]),
        np.concatenate([positions, t[-1:]]),
        np.concatenate([quats, q[-1:]]),
        np.concatenate([states, g[-1:]]).astype(np.int8),
    )


class ApplianceSimulator:
    """One object's MuJoCo model, reused for each execution on it (reset every time).

    ``ApplianceSimulator(obj).execute(trajectory, task)`` runs a part-frame trajectory
    for a task of the object and returns a :class:`SimResult`.
    """

    def __init__(self, obj: ObjectRecord, config: SimConfig | None = None) -> None:
        import mujoco

        self.object = obj
        self.config = config or SimConfig()
        self.appliance: SimAppliance = sim_appliance(obj)
        self.mjcf = build_mjcf(self.appliance, self.config, obj.id)
        self._mj = mujoco
        self.model = mujoco.MjModel.from_xml_string(self.mjcf)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._gripper_body = m.body("gripper").id
        self._gripper_qpos = m.jnt_qposadr[m.joint("gripper").id]
        self._finger_qpos = [m.jnt_qposadr[m.joint(b.name).id] for b in BOXES if b.finger]
        self._joint_qpos = {pid: int(m.jnt_qposadr[m.joint(pid).id]) for pid in obj.parts}
        self._joint_ids = {pid: int(m.joint(pid).id) for pid in obj.parts}
        # Per geom: -1 the gripper, 0 fixed (body and support), k the k-th part (1-based).
        category = np.full(m.ngeom, -1, dtype=np.int64)
        part_index = {pid: k + 1 for k, pid in enumerate(obj.parts)}
        for g in range(m.ngeom):
            body = int(m.geom_bodyid[g])
            name = m.body(body).name
            if body == 0:
                category[g] = 0
            elif name in part_index:
                category[g] = part_index[name]
        self._category = category
        self._part_index = part_index

    def operation(self, task: TaskKey) -> PartOperation:
        """The operation the task's instruction asks of its part."""
        if task.object_id != self.object.id:
            raise SimulationError(f"task {task} is not of object {self.object.id}")
        try:
            return self.appliance.model.operation(task.manual_id, task.step)
        except KeyError:
            raise SimulationError(
                f"{self.object.id} has no operation for step {task.step} of {task.manual_id} "
                "(info.yaml operations)"
            ) from None

    def execute(self, trajectory: Trajectory, task: TaskKey, *, record: bool = False) -> SimResult:
        """Run ``trajectory`` (part frame of the task's part) and judge the task.

        With ``record``, the result keeps :class:`SimFrame` s at the config's frame rate.
        """
        op = self.operation(task)
        return self.run(trajectory, op, record=record)

    def run(self, trajectory: Trajectory, op: PartOperation, *, record: bool = False) -> SimResult:
        mj, m, d, config = self._mj, self.model, self.data, self.config
        frame = self.appliance.part_frames[op.part_id]
        plan = schedule(frame.trajectory_to_world(trajectory), config)
        n_steps = max(1, math.ceil(plan.duration / config.timestep_s))
        times = (np.arange(n_steps, dtype=np.float64) + 1.0) * config.timestep_s
        positions, quats, states = plan.at(times)
        wxyz = quats[:, [3, 0, 1, 2]]
        half_gap = np.array([GAP_M[GripperState(s)] / 2 for s in range(3)])[states]

        mj.mj_resetData(m, d)
        q_adr = self._joint_qpos[op.part_id]
        d.qpos[q_adr] = op.q_from
        a = self._gripper_qpos
        d.qpos[a : a + 3] = plan.positions[0]
        d.qpos[a + 3 : a + 7] = plan.rotations[0][[3, 0, 1, 2]]
        for adr in self._finger_qpos:
            d.qpos[adr] = GAP_M[GripperState(int(plan.states[0]))] / 2
        d.mocap_pos[0] = plan.positions[0]
        d.mocap_quat[0] = plan.rotations[0][[3, 0, 1, 2]]
        d.ctrl[:] = d.qpos[self._finger_qpos[0]]
        mj.mj_forward(m, d)

        target = self._part_index[op.part_id]
        joint_id = self._joint_ids[op.part_id]
        direction = op.direction
        span = abs(op.q_to - op.q_from)
        # The joint limit on the ``from`` side: pushing into it is pushing backwards.
        from_is_lower = direction > 0
        limit_type = int(mj.mjtConstraint.mjCNSTR_LIMIT_JOINT)
        touched = False
        blocked = 0.0
        deepest = -math.inf
        backwards = 0.0
        pushed_back = 0.0
        every = max(1, round(1.0 / (config.record_fps * config.timestep_s)))
        frames: list[SimFrame] = []
        category = self._category
        body = self._gripper_body
        for i in range(n_steps):
            d.mocap_pos[0] = positions[i]
            d.mocap_quat[0] = wxyz[i]
            d.ctrl[0] = d.ctrl[1] = half_gap[i]
            mj.mj_step(m, d)
            ncon = d.ncon
            if ncon:
                pairs = category[d.contact.geom[:ncon]]
                gripper = (pairs == -1).any(axis=1)
                others = np.where(pairs[:, 0] == -1, pairs[:, 1], pairs[:, 0])[gripper]
                if (others == target).any():
                    touched = True
                    for r in np.flatnonzero(d.efc_type[: d.nefc] == limit_type):
                        if d.efc_id[r] == joint_id and d.efc_force[r] > 0:
                            q_now = d.qpos[q_adr]
                            lo, hi = m.jnt_range[joint_id]
                            at_from = (q_now - lo < hi - q_now) == from_is_lower
                            if at_from:
                                pushed_back += float(d.efc_force[r]) * config.timestep_s
                if (others == 0).any():
                    deviation = float(np.linalg.norm(d.xpos[body] - positions[i]))
                    blocked = max(blocked, deviation)
            moved = (d.qpos[q_adr] - op.q_from) * direction
            deepest = max(deepest, moved)
            backwards = min(backwards, moved)
            stop = blocked > config.collision_m
            if record and (i % every == 0 or i == n_steps - 1 or stop):
                frames.append(self._frame(float(times[i]), GripperState(int(states[i]))))
            if stop:
                # A collision ends the execution, as a force-limited arm's controller
                # would: driven on, the weld pushes the gripper through the body with
                # unbounded force, and the energy stored in those contacts can fling the
                # part through its travel when it is released.
                break
        executed = i + 1

        q_final = float(d.qpos[q_adr])
        final = (q_final - op.q_from) * direction
        displacement = deepest if op.joint.type == "press" else final
        fraction = displacement / span
        collided = blocked > config.collision_m
        success = bool(fraction >= config.success_fraction and not collided)
        reason: FailureReason | None = None
        if not success:
            if collided:
                reason = FailureReason.COLLISION
            elif not touched:
                reason = FailureReason.MISSED_PART
            elif fraction < config.touched_fraction and (
                backwards < -config.touched_fraction * span or pushed_back > 1e-3
            ):
                reason = FailureReason.WRONG_DIRECTION
            else:
                reason = FailureReason.NOT_ENOUGH_TRAVEL
        return SimResult(
            success=success,
            reason=reason,
            fraction=float(fraction),
            displacement=float(displacement),
            q_final=q_final,
            touched=touched,
            blocked_m=blocked,
            seconds=float(executed * config.timestep_s),
            steps=executed,
            frames=tuple(frames),
        )

    def pose(self, frame: SimFrame) -> None:
        """Put the model's gripper and parts where ``frame`` has them (for rendering)."""
        d, a = self.data, self._gripper_qpos
        d.qpos[a : a + 3] = frame.position
        x, y, z, w = frame.rotation
        d.qpos[a + 3 : a + 7] = (w, x, y, z)
        for adr in self._finger_qpos:
            d.qpos[adr] = frame.gap / 2
        for pid, value in frame.joints.items():
            d.qpos[self._joint_qpos[pid]] = value

    def _frame(self, time: float, state: GripperState) -> SimFrame:
        d = self.data
        p = d.xpos[self._gripper_body]
        w, x, y, z = d.xquat[self._gripper_body]
        gap = float(sum(d.qpos[adr] for adr in self._finger_qpos))
        return SimFrame(
            time,
            (float(p[0]), float(p[1]), float(p[2])),
            (float(x), float(y), float(z), float(w)),
            gap,
            state,
            {pid: float(d.qpos[adr]) for pid, adr in self._joint_qpos.items()},
        )


class Simulators:
    """One :class:`ApplianceSimulator` per object of a dataset, built on first use.

    ``Simulators(dataset.objects).execute(task, trajectory)`` runs a trajectory for any
    task; objects without kinematics raise :class:`SimulationError`.
    """

    def __init__(self, objects: dict[str, ObjectRecord], config: SimConfig | None = None) -> None:
        self.objects = objects
        self.config = config or SimConfig()
        self._built: dict[str, ApplianceSimulator] = {}

    def simulator(self, object_id: str) -> ApplianceSimulator:
        if object_id not in self._built:
            if object_id not in self.objects:
                raise SimulationError(f"no object {object_id!r} in the dataset")
            self._built[object_id] = ApplianceSimulator(self.objects[object_id], self.config)
        return self._built[object_id]

    def execute(self, task: TaskKey, trajectory: Trajectory, *, record: bool = False) -> SimResult:
        return self.simulator(task.object_id).execute(trajectory, task, record=record)
