"""Simulated executions per second: every expert demonstration of the default set in MuJoCo.

    python benchmarks/sim.py [--dataset DIR]

Generates the default synthetic dataset in-process (or reads ``--dataset``), builds
each object's MuJoCo model once, executes every expert demonstration of every task and
reports executions per second, the expert success rate and the failure reasons. The
baseline, in the same process: raw ``mj_step`` throughput on the same models (the
gripper resting, no contact), so that the figure reads as a ratio — how much of a bare
physics step an execution's step costs, contacts and bookkeeping included. The last
line of the output is one JSON object.
"""

from __future__ import annotations

import argparse
import collections
import json
import time
from pathlib import Path

from robobarista_core.dataset import Dataset
from robobarista_core.sim import Simulators

#: Bare steps per model for the baseline.
BASELINE_STEPS = 2000


def load(dataset: Path | None) -> Dataset:
    if dataset is not None:
        from robobarista_core.dataset import read_dataset

        return read_dataset(dataset)
    from robobarista_core.synth import SynthConfig, generate

    return generate(SynthConfig(), progress=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--dataset", type=Path, default=None, help="a dataset folder")
    args = parser.parse_args()
    import mujoco

    dataset = load(args.dataset)
    tasks = [t for t in dataset.tasks() if t.expert]
    simulators = Simulators(dataset.objects)
    start = time.perf_counter()
    for obj_id in dataset.objects:
        simulators.simulator(obj_id)
    build_seconds = time.perf_counter() - start

    start = time.perf_counter()
    outcomes = [simulators.execute(t.key, t.expert[0].trajectory) for t in tasks]
    seconds = time.perf_counter() - start
    steps = sum(r.steps for r in outcomes)

    baseline_start = time.perf_counter()
    for obj_id in dataset.objects:
        sim = simulators.simulator(obj_id)
        mujoco.mj_resetData(sim.model, sim.data)
        for _ in range(BASELINE_STEPS):
            mujoco.mj_step(sim.model, sim.data)
    baseline_seconds = time.perf_counter() - baseline_start
    raw_steps_per_second = BASELINE_STEPS * len(dataset.objects) / baseline_seconds

    reasons = collections.Counter(str(r.reason) for r in outcomes if not r.success)
    success = sum(r.success for r in outcomes) / len(outcomes)
    figures = {
        "executions": len(outcomes),
        "seconds": round(seconds, 3),
        "executions_per_second": round(len(outcomes) / seconds, 1),
        "model_build_seconds": round(build_seconds, 3),
        "objects": len(dataset.objects),
        "steps_per_execution": round(steps / len(outcomes), 1),
        "execution_steps_per_second": round(steps / seconds),
        "raw_steps_per_second": round(raw_steps_per_second),
        "step_cost_ratio": round(raw_steps_per_second / (steps / seconds), 2),
        "expert_success_rate": round(100 * success, 1),
        "failures": dict(reasons),
    }
    print(
        f"{figures['executions']} expert executions in {seconds:.2f} s: "
        f"{figures['executions_per_second']} per second (target >= 20); models built in "
        f"{build_seconds:.2f} s; an execution's step costs {figures['step_cost_ratio']}x a bare "
        f"mj_step ({figures['raw_steps_per_second']}/s); experts succeed on "
        f"{figures['expert_success_rate']} % ({dict(reasons)})"
    )
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
