"""Simulated execution of trajectories on the appliances, in MuJoCo.

Would a transferred trajectory actually operate the part? :class:`ApplianceSimulator`
builds a MuJoCo model of an object from its appliance model (``info.yaml``
``primitives``, ``part_poses``, ``joints``, ``operations``; convex pieces of its
clouds where it has no primitives), carries a two-finger gripper along a part-frame
trajectory and says whether the part's joint went at least
:data:`SUCCESS_FRACTION` of the way the instruction asks, and if not, why
(:class:`FailureReason`)::

    from robobarista_core.sim import Simulators
    result = Simulators(dataset.objects).execute(task.key, trajectory)
    result.success, result.fraction, result.reason

:func:`simulate_results` adds success rates to a cross-validation's results;
:func:`render_video` films a recorded execution offscreen.
"""

from robobarista_core.sim.config import SUCCESS_FRACTION, SimConfig
from robobarista_core.sim.evaluation import simulate_results, write_simulation_report
from robobarista_core.sim.execution import (
    ApplianceSimulator,
    FailureReason,
    SimFrame,
    SimResult,
    Simulators,
)
from robobarista_core.sim.model import SimulationError, build_mjcf, sim_appliance
from robobarista_core.sim.video import VideoUnavailableError, render_video

__all__ = [
    "SUCCESS_FRACTION",
    "ApplianceSimulator",
    "FailureReason",
    "SimConfig",
    "SimFrame",
    "SimResult",
    "SimulationError",
    "Simulators",
    "VideoUnavailableError",
    "build_mjcf",
    "render_video",
    "sim_appliance",
    "simulate_results",
    "write_simulation_report",
]
