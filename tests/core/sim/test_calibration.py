"""Calibration of the simulator: experts operate their parts, chance and mirrored ones do not.

The figures of the default set are in the README (benchmarks/sim.py measures them).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from robobarista_core import rotations
from robobarista_core.dataset import Dataset
from robobarista_core.dataset.appliance import Joint
from robobarista_core.learning import create
from robobarista_core.sim import FailureReason, Simulators
from robobarista_core.sim.execution import schedule
from robobarista_core.trajectory import Trajectory


def mirrored(trajectory: Trajectory, joint: Joint) -> Trajectory:
    """An expert demonstration with its motion along the joint reversed: the same approach
    and grasp, then the part driven the other way (the expert's keyframes: approach,
    contact, along the joint, release, retreat; poses in the part frame)."""
    t = trajectory.translations.copy()
    q = trajectory.rotations.copy()
    axis, origin = np.asarray(joint.axis), np.asarray(joint.origin)
    if joint.type == "revolute":
        for i in range(len(t)):
            relative = rotations.multiply(q[i], rotations.conjugate(q[0]))
            relative = relative if relative[3] >= 0 else -relative  # q and -q: one rotation
            angle = float(rotations.angle_between(relative, rotations.IDENTITY))
            vector = relative[:3]
            sign = 1.0 if float(vector @ axis) >= 0 else -1.0
            turn = rotations.from_axis_angle(axis, -2 * sign * angle)
            t[i] = rotations.rotate(turn, t[i] - origin) + origin
            q[i] = rotations.multiply(turn, q[i])
    else:
        last = len(t) - 2  # the release, before the retreat
        shifts = [(t[min(i, last)] - t[1]) @ axis if i >= 1 else 0.0 for i in range(len(t))]
        for i, s in enumerate(shifts):
            t[i] = t[i] - 2 * s * axis
    return trajectory.with_poses(t, q)


def test_experts_operate_at_least_90_percent_of_tasks(default_dataset: Dataset) -> None:
    """Measured on every task of the default set (about 250), the figure the issue and the
    README state: on a 24-object subset (about 50 tasks) one task is two points and the
    sampling error at 90 % is four, so a subset says little about "≥ 90 % of tasks".
    The default set is generated once per session (the synthetic set's own tests share
    it); its 250 executions take about ten seconds."""
    simulators = Simulators(default_dataset.objects)
    outcomes = [
        simulators.execute(task.key, task.expert[0].trajectory) for task in default_dataset.tasks()
    ]
    rate = np.mean([r.success for r in outcomes])
    assert len(outcomes) >= 200
    assert rate >= 0.9, [str(r.reason) for r in outcomes if not r.success]


def test_chance_transfers_operate_at_most_15_percent_of_tasks(sim_dataset: Dataset) -> None:
    simulators = Simulators(sim_dataset.objects)
    successes = []
    for fold in sim_dataset.fold_ids:
        train, test = sim_dataset.split(fold)
        model = create("chance").fit(train)
        for task in test.tasks():
            trajectory = model.predict(task.part.points, task.instruction)
            successes.append(simulators.execute(task.key, trajectory).success)
    assert np.mean(successes) <= 0.15


def test_mirrored_experts_fail(sim_dataset: Dataset) -> None:
    simulators = Simulators(sim_dataset.objects)
    wrong_way = []
    for task in sim_dataset.tasks():
        simulator = simulators.simulator(task.key.object_id)
        expert = task.expert[0].trajectory
        if not simulator.execute(expert, task.key).success:
            continue  # only where the expert itself succeeds
        joint = simulator.operation(task.key).joint
        if joint.type == "press":
            # Mirrored, a press ends where it touches the button, which the fingertips
            # (FINGERTIP_REACH_M beyond the tool point) already push in: no mirror of a press.
            continue
        result = simulator.execute(mirrored(expert, joint), task.key)
        assert not result.success, task.key
        assert result.fraction < 0.6
        # Driven the wrong way: so judged, or stopped by a collision on the way back.
        wrong_way.append(result.reason == FailureReason.WRONG_DIRECTION or result.fraction < 0)
    assert len(wrong_way) >= 20
    # Mostly driven the wrong way; pressing into a limit never counts as travel.
    assert sum(wrong_way) >= len(wrong_way) // 2


def test_the_same_execution_twice_gives_the_same_result(sim_dataset: Dataset) -> None:
    task = sim_dataset.tasks()[0]
    trajectory = task.crowd[0].trajectory
    first = Simulators(sim_dataset.objects).execute(task.key, trajectory, record=True)
    again = Simulators(sim_dataset.objects).execute(task.key, trajectory, record=True)
    assert first == again  # every float, every recorded frame


@pytest.mark.parametrize("noise_m", [0.05])
def test_a_trajectory_far_off_the_part_misses_it(sim_dataset: Dataset, noise_m: float) -> None:
    task = sim_dataset.tasks()[0]
    expert = task.expert[0].trajectory
    away = expert.with_poses(expert.translations + np.array([0.0, 0.0, 0.4]), expert.rotations)
    result = Simulators(sim_dataset.objects).execute(task.key, away)
    assert not result.success
    assert result.reason == FailureReason.MISSED_PART
    assert not result.touched


def test_a_collision_ends_the_execution(sim_dataset: Dataset) -> None:
    """Driven on into the body, MuJoCo's weld would push the gripper through it with
    unbounded force, and the energy stored in those contacts could fling the part through
    its travel when released (a mirrored fridge handle reached full travel): the
    execution stops at the collision, as a force-limited arm would, and the part stays
    where the collision left it."""
    simulators = Simulators(sim_dataset.objects)
    checked = 0
    for task in sim_dataset.tasks():
        simulator = simulators.simulator(task.key.object_id)
        expert = task.expert[0].trajectory
        if simulator.operation(task.key).joint.type == "press":
            continue
        t = expert.translations
        approach = (t[1] - t[0]) / np.linalg.norm(t[1] - t[0])
        # The same approach, then 15 cm on along it: through the part into the appliance.
        through = t + np.where(np.arange(len(t))[:, None] >= 1, 0.15 * approach, 0.0)
        result = simulator.execute(expert.with_poses(through, expert.rotations), task.key)
        if result.reason != FailureReason.COLLISION:
            continue
        frame = simulator.appliance.part_frames[task.part.id]
        planned = schedule(frame.trajectory_to_world(expert.with_poses(through, expert.rotations)),
                           simulator.config)  # fmt: skip
        assert result.blocked_m > simulator.config.collision_m
        # Stopped where the gripper was first blocked beyond the limit, not at the end.
        assert result.steps < math.ceil(planned.duration / simulator.config.timestep_s)
        assert not result.success
        checked += 1
    assert checked >= 10
