"""Expert and crowd demonstrations, built from the true kinematics of a part.

Everything here works in the world frame; the generator converts the result to
the part frame. A demonstration is a short list of *keyframes* (gripper state,
position, orientation matrix), as a person places them in the web editor.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robobarista_core import rotations
from robobarista_core.synth.catalog import Grasp, JointType
from robobarista_core.synth.geometry import F, axis_rotation, frame_from
from robobarista_core.trajectory import GripperState, Trajectory, Waypoint

Keyframe = tuple[GripperState, F, F]  # state, position (3,), orientation (3, 3)

OPEN, CLOSED, HOLDING = GripperState.OPEN, GripperState.CLOSED, GripperState.HOLDING

#: Bad behaviours of crowd workers, and the behaviours that are reasonable attempts.
BAD_MODES = ("sloppy", "wrong_direction", "wrong_gripper", "random", "seed_lazy", "wrong_part")
GOOD_MODES = ("good", "seed_edit")


@dataclass(frozen=True)
class Operation:
    """One operation of a part in the world frame: the joint moves from ``q_from`` to ``q_to``."""

    joint: JointType
    axis: F
    origin: F
    q_from: float
    q_to: float
    contact: F  # at joint value 0
    approach: F  # at joint value 0
    finger: F
    grasp: Grasp

    def pose(self, q: float) -> tuple[F, F, F]:
        """Contact position, gripper orientation and approach direction at joint value q."""
        base = frame_from(self.approach, self.finger)
        if self.joint == "revolute":
            R = axis_rotation(self.axis, q)
            return self.origin + R @ (self.contact - self.origin), R @ base, R @ self.approach
        return self.contact + self.axis * q, base, self.approach


@dataclass(frozen=True)
class CrowdModel:
    """How simulated crowd workers behave: one place for every knob of the crowd model.

    Calibrated to the real crowd data's aggregate figures
    (:mod:`robobarista_core.synth.calibration`, DESIGN.md): agreement within a task
    (median DTW-MT of same-task pairs 7.2, 68 % below 10), diversity over the whole data
    (random pairs: mean 29.7, 10 % below 10) and gripper use (0.77 changes per
    demonstration). A worker of skill s ∈ [0, 1] (Beta(``skill_a``, ``skill_b``))
    misbehaves in a demonstration with probability
    clip(``bad_base`` + ``bad_slope``·(1 − s), ``bad_min``, ``bad_max``) in one of
    :data:`BAD_MODES` (weights ``bad_mode_weights`` times a Dirichlet habit of the
    worker's); never more than half of a task's crowd misbehaves.
    """

    skill_a: float = 3.0
    skill_b: float = 1.8
    bad_base: float = 0.03
    bad_slope: float = 0.2
    bad_min: float = 0.03
    bad_max: float = 0.85
    #: Sloppy, wrong direction and wrong gripper are common; random clicks, unedited
    #: seeds and the wrong part are rare (they are what makes crowd data look noisy).
    bad_mode_weights: tuple[float, ...] = (1.0, 0.6, 0.5, 0.05, 0.1, 0.1)
    #: Of the reasonable attempts, the share that edits the seed (keeps its start roughly).
    seed_edit: float = 0.25
    # Placement error of a reasonable attempt: a per-worker offset (m), jitter per
    # keyframe (m) and tilt (deg), each a base plus a part that grows as skill falls.
    bias_m: tuple[float, float] = (0.012, 0.035)
    jitter_m: tuple[float, float] = (0.003, 0.01)
    rotation_deg: tuple[float, float] = (6.0, 11.0)
    approach_tilt_deg: float = 20.0
    #: Standard deviation of the fraction of the joint's travel a worker operates.
    travel_sd: float = 0.2
    #: Habits, each the largest per-worker probability (uniform below it).
    early_close: float = 0.4
    skip_retreat: float = 0.3
    coarse: float = 0.6
    #: Workers who do not bother with the gripper: keep the approach state throughout
    #: (no grasp), or never open it again at the end (no release).
    no_grasp: float = 0.3
    no_release: float = 0.4
    #: Workers who push a button or a lever with the gripper left open.
    push_open: float = 0.0
    #: Where a reasonable attempt starts (metres before the contact) and how far it
    #: retreats after the release (uniform in each range).
    approach_m: tuple[float, float] = (0.08, 0.25)
    retreat_m: tuple[float, float] = (0.05, 0.2)


#: The crowd model the generator uses (the calibrated default).
CROWD_MODEL = CrowdModel()


@dataclass
class Worker:
    """A simulated crowd worker with a persistent skill and habits."""

    id: str
    skill: float
    p_bad: float
    bad_weights: F
    bias: F
    jitter: float
    rot_sigma: float
    early_close: float
    skip_retreat: float
    coarse: float
    activity: float
    no_grasp: float = 0.0
    no_release: float = 0.0
    push_open: float = 0.0
    extra: dict[str, float] = field(default_factory=dict)


def make_workers(
    rng: np.random.Generator, count: int, model: CrowdModel | None = None
) -> list[Worker]:
    model = model or CROWD_MODEL
    workers = []
    for k in range(count):
        skill = float(rng.beta(model.skill_a, model.skill_b))
        weights = rng.dirichlet(np.full(len(BAD_MODES), 0.8)) + 0.02
        weights = weights * np.asarray(model.bad_mode_weights)
        p_bad = model.bad_base + model.bad_slope * (1 - skill) ** 1.1
        workers.append(
            Worker(
                id=f"W{k + 1:04d}",
                skill=skill,
                p_bad=float(np.clip(p_bad, model.bad_min, model.bad_max)),
                bad_weights=weights / weights.sum(),
                bias=rng.normal(scale=model.bias_m[0] + model.bias_m[1] * (1 - skill), size=3),
                jitter=model.jitter_m[0] + model.jitter_m[1] * (1 - skill),
                rot_sigma=float(
                    np.radians(model.rotation_deg[0] + model.rotation_deg[1] * (1 - skill))
                ),
                early_close=float(rng.uniform(0, model.early_close)),
                skip_retreat=float(rng.uniform(0, model.skip_retreat)),
                coarse=float(rng.uniform(0, model.coarse)),
                activity=float(rng.lognormal(0.0, 0.9)),
                no_grasp=float(rng.uniform(0, model.no_grasp)),
                no_release=float(rng.uniform(0, model.no_release)),
                push_open=float(rng.uniform(0, model.push_open)),
            )
        )
    return workers


def choose_modes(
    workers: list[Worker], rng: np.random.Generator, model: CrowdModel | None = None
) -> list[str]:
    """How each of a task's workers behaves; at most half of them misbehave."""
    model = model or CROWD_MODEL
    modes = []
    for worker in workers:
        if rng.uniform() < worker.p_bad:
            pick = int(rng.choice(len(BAD_MODES), p=worker.bad_weights))
            modes.append(str(BAD_MODES[pick]))
        else:
            modes.append("seed_edit" if rng.uniform() < model.seed_edit else "good")
    bad = [i for i, m in enumerate(modes) if m in BAD_MODES]
    limit = len(modes) // 2
    if len(bad) > limit:
        for i in rng.choice(bad, size=len(bad) - limit, replace=False).tolist():
            modes[i] = "good"
    return modes


def keyframes(
    op: Operation,
    *,
    q_from: float,
    q_to: float,
    pre: float,
    retreat: float | None,
    steps: int,
    grasp: Grasp | str,
    approach_tilt: F | None = None,
    close_early: float = 0.0,
    release: bool = True,
) -> list[Keyframe]:
    """Approach, take or touch, operate along the joint, release (unless not
    ``release``: the gripper stays as it operated), retreat."""
    p0, R0, a0 = op.pose(q_from)
    p1, R1, a1 = op.pose(q_to)
    a_pre = a0 if approach_tilt is None else approach_tilt @ a0
    if grasp == "hold":
        approach_state, operate_state, release_state = OPEN, HOLDING, OPEN
    elif grasp == "push":
        approach_state = operate_state = release_state = CLOSED
    elif grasp == "open":
        approach_state = operate_state = release_state = OPEN
    else:  # "grab": grasp a part that should be pushed
        approach_state, operate_state, release_state = OPEN, HOLDING, OPEN
    if not release:
        release_state = operate_state
    out: list[Keyframe] = [(approach_state, p0 - a_pre * pre, R0)]
    if close_early > 0 and operate_state != approach_state:
        early = p0 - a0 * close_early
        out += [(approach_state, early, R0), (operate_state, early, R0)]
    else:
        out += [(approach_state, p0, R0), (operate_state, p0, R0)]
    for k in range(1, steps + 1):
        p, R, _ = op.pose(q_from + (q_to - q_from) * k / steps)
        out.append((operate_state, p, R))
    out.append((release_state, p1, R1))
    if retreat is not None:
        out.append((release_state, p1 - a1 * retreat, R1))
    return out


def expert(op: Operation, rng: np.random.Generator) -> list[Keyframe]:
    return keyframes(
        op,
        q_from=op.q_from,
        q_to=op.q_to,
        pre=float(rng.uniform(0.10, 0.15)),
        retreat=float(rng.uniform(0.08, 0.12)),
        steps=arc_steps(op, op.q_to - op.q_from),
        grasp=op.grasp,
    )


def arc_steps(op: Operation, delta: float) -> int:
    if op.joint == "revolute":
        return max(1, int(np.ceil(abs(delta) / np.radians(15))))
    return 1


def random_rotation(rng: np.random.Generator, sigma: float) -> F:
    axis = rng.normal(size=3)
    return axis_rotation(axis / np.linalg.norm(axis), float(rng.normal(scale=sigma)))


def perturb(
    frames: list[Keyframe],
    rng: np.random.Generator,
    *,
    offset: F,
    jitter: float,
    demo_rotation: F,
    rot_sigma: float,
) -> list[Keyframe]:
    """A person's placement error: one offset and tilt for the demo, jitter per keyframe.

    Keyframes of equal pose (a gripper change) stay equal.
    """
    out: list[Keyframe] = []
    previous: tuple[F, F, F, F] | None = None
    for state, p, R in frames:
        if (
            previous is not None
            and np.array_equal(p, previous[0])
            and np.array_equal(R, previous[1])
        ):
            out.append((state, previous[2], previous[3]))
            continue
        q = p + offset + rng.normal(scale=jitter, size=3)
        S = random_rotation(rng, rot_sigma) @ demo_rotation @ R
        out.append((state, q, S))
        previous = (p, R, q, S)
    return out


def crowd(
    op: Operation,
    mode: str,
    worker: Worker,
    rng: np.random.Generator,
    *,
    seed: list[Keyframe] | None,
    other: Operation | None,
    model: CrowdModel | None = None,
) -> list[Keyframe]:
    """One crowd demonstration of ``op`` by ``worker`` behaving as ``mode``."""
    model = model or CROWD_MODEL
    if mode == "seed_lazy" and seed is None:
        mode = "sloppy"
    if mode == "wrong_part" and other is None:
        mode = "wrong_direction"
    if mode == "random":
        return _random_motion(op, rng)
    if mode == "seed_lazy":
        assert seed is not None
        shift = rng.normal(scale=0.01, size=3)
        return perturb(
            seed, rng, offset=shift, jitter=0.003, demo_rotation=np.eye(3),
            rot_sigma=np.radians(2),
        )  # fmt: skip
    sloppy = mode == "sloppy"
    target_op = other if (mode == "wrong_part" and other is not None) else op
    delta = target_op.q_to - target_op.q_from
    scale = float(np.clip(rng.normal(1.0, model.travel_sd), 0.7, 1.3))
    if sloppy:
        scale = float(rng.uniform(0.25, 1.7))
    if mode == "wrong_direction":
        scale = -float(rng.uniform(0.6, 1.1))
    q_to = target_op.q_from + delta * scale
    steps = arc_steps(target_op, q_to - target_op.q_from)
    if rng.uniform() < worker.coarse:
        steps = max(1, steps // 2)
    grasp: str = target_op.grasp
    if mode == "wrong_gripper":
        if target_op.grasp == "hold":
            grasp = str(rng.choice(["push", "open"]))
        else:
            grasp = str(rng.choice(["grab", "open"]))
    if grasp == "hold" and rng.uniform() < worker.no_grasp:
        grasp = "open"  # operated with the gripper left open
    elif grasp == "push" and rng.uniform() < worker.push_open:
        grasp = "open"  # pushed with the gripper left open
    tilt = random_rotation(rng, np.radians(model.approach_tilt_deg if not sloppy else 40))
    if mode == "wrong_direction" and target_op.joint == "press":
        # Pressing from the wrong side: the approach is off by a right angle or more.
        tilt = random_rotation(rng, np.radians(20)) @ _turn_away(target_op, rng)
    frames = keyframes(
        target_op,
        q_from=target_op.q_from,
        q_to=q_to,
        pre=float(rng.uniform(*model.approach_m)),
        retreat=None
        if rng.uniform() < worker.skip_retreat
        else float(rng.uniform(*model.retreat_m)),
        steps=steps,
        grasp=grasp,
        approach_tilt=tilt,
        close_early=float(rng.uniform(0.01, 0.03)) if rng.uniform() < worker.early_close else 0.0,
        release=rng.uniform() >= worker.no_release,
    )
    if mode == "seed_edit" and seed is not None:
        # The worker dragged the seed's waypoints onto the part but kept its first pose
        # roughly where it was.
        state, p, R = frames[0]
        sp, sR = seed[0][1], seed[0][2]
        mix = float(rng.uniform(0.4, 0.8))
        blended = rotations.slerp(rotations.from_matrix(R), rotations.from_matrix(sR), [1 - mix])[0]
        frames[0] = (state, mix * p + (1 - mix) * sp, rotations.to_matrix(blended))
    offset = worker.bias + rng.normal(scale=0.004, size=3)
    jitter, rot_sigma = worker.jitter, worker.rot_sigma
    demo_rot = random_rotation(rng, worker.rot_sigma)
    if sloppy:
        offset = offset + rng.normal(scale=0.045, size=3)
        jitter, rot_sigma = jitter * 3, rot_sigma * 3
        demo_rot = random_rotation(rng, np.radians(40))
    elif mode == "wrong_direction" and target_op.joint == "press":
        demo_rot = tilt
    return perturb(
        frames, rng, offset=offset, jitter=jitter, demo_rotation=demo_rot, rot_sigma=rot_sigma
    )


def _turn_away(op: Operation, rng: np.random.Generator) -> F:
    """A rotation that turns the approach direction by 70° to 130°."""
    side = np.cross(op.approach, rng.normal(size=3))
    return axis_rotation(side / np.linalg.norm(side), float(np.radians(rng.uniform(70, 130))))


def _random_motion(op: Operation, rng: np.random.Generator) -> list[Keyframe]:
    """A worker who clicks around: a few random poses near the part."""
    centre, R0, _ = op.pose(op.q_from)
    frames: list[Keyframe] = []
    state = OPEN if rng.uniform() < 0.6 else CLOSED
    for _ in range(int(rng.integers(3, 6))):
        direction = rng.normal(size=3)
        p = centre + direction / np.linalg.norm(direction) * rng.uniform(0.03, 0.16)
        frames.append((state, p, random_rotation(rng, np.radians(60)) @ R0))
        if rng.uniform() < 0.3:
            state = GripperState(int(rng.choice([OPEN, CLOSED, HOLDING])))
    return frames


def to_trajectory(frames: list[Keyframe]) -> Trajectory:
    """Keyframes → trajectory; the held pose is repeated wherever the gripper changes.

    A keyframe that repeats the previous one in the same state is dropped.
    """
    waypoints: list[Waypoint] = []
    for state, p, R in frames:
        wp = Waypoint.make(state, p, rotations.from_matrix(R))
        if waypoints and waypoints[-1] == wp:
            continue
        waypoints.append(wp)
    return Trajectory.from_waypoints(waypoints)


def from_trajectory(trajectory: Trajectory) -> list[Keyframe]:
    return [
        (GripperState(int(g)), t.copy(), rotations.to_matrix(q))
        for g, t, q in zip(
            trajectory.gripper, trajectory.translations, trajectory.rotations, strict=True
        )
    ]
