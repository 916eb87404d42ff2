"""Load test of the prediction API: N robots asking for trajectories at once, under uvicorn.

Starts the real platform (``robobarista serve --demo``: the default synthetic dataset,
uvicorn on 127.0.0.1, one process) on a throw-away data folder, trains the default
model here (``ours``, its default configuration, on the same data: what a retrain job
trains), stores it in the platform's registry as the serving version, and waits until
the server has loaded it. Then ``--clients`` concurrent robots, each with its own API
key and its own part (a 3000-point cloud of a default-set part, placed in the world at
a random pose, with its instruction), ask ``POST /api/v1/predict`` (world frame, k = 1)
over and over for ``--duration-s``, with a think time drawn from an exponential of mean
``--think-s`` between their requests (a robot asks before it moves; 0: back to back).
A probe asks the trivial ``/utils/health`` every 100 ms meanwhile. Halfway through, a
new version of the model is promoted (``--swap``): the server swaps it in under load,
and the latencies of the requests answered within 2 s of the swap are reported apart.

For comparison, the same model (loaded from the same artefact) predicts the same
queries in this process, on one torch thread as the server does: ``model.predict``
alone, and the whole service function (part frame from the world points, ranking, the
answer's waypoints).

The server's CPU time per answered request is measured too (from /proc): unlike the
latencies, it does not depend on what else the machine runs. The table goes to stdout;
the LAST line is one JSON object (``clients``, ``p50_ms``, ``p99_ms``, ``errors``,
``inprocess_predict_ms_p50``, ``server_cpu_ms_per_request``, ...). Targets: p99 < 100 ms,
no error.

    python benchmarks/predict_load.py [--clients 50] [--duration-s 30] [--think-s 1]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import random
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import httpx2 as httpx
import numpy as np
import torch
from sqlalchemy.orm import Session

from robobarista_core.dataset.model import PointCloud
from robobarista_core.learning import create, model_class
from robobarista_core.part_frame import part_frame_from_points
from robobarista_core.rotations import from_axis_angle, to_matrix
from robobarista_core.synth import SynthConfig, generate
from server.blobstore import BlobStore
from server.config import Settings
from server.db import make_engine
from server.harness import LocalPlatform
from server.services import api_keys, predictions, registry
from server.services.training_data import current_training_set

API = "/api/v1"
POINTS = 3000


@dataclass
class Recorder:
    latencies: list[tuple[float, float]] = field(default_factory=list)  # (end time, seconds)
    trivial: list[float] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    versions: set[int] = field(default_factory=set)


def _queries(clients: int, seed: int) -> list[tuple[PointCloud, str, dict[str, Any]]]:
    """Per robot: its part's 3000 points in the world (a random pose) and instruction,
    and the JSON body of its request."""
    rng = np.random.default_rng(seed)
    tasks = generate(SynthConfig()).tasks()
    out = []
    for k in range(clients):
        task = tasks[(k * 7) % len(tasks)]
        xyz = task.part.points.xyz
        pick = rng.choice(len(xyz), POINTS, replace=len(xyz) < POINTS)
        spin = to_matrix(from_axis_angle([0.0, 0.0, 1.0], rng.uniform(-np.pi, np.pi)))
        world = xyz[pick] @ np.asarray(spin).T + rng.uniform([-0.5, 0.5, 0.6], [0.5, 1.5, 1.2])
        world += rng.normal(scale=0.0005, size=world.shape)  # the duplicates are not exact
        body = {"points": np.round(world, 5).tolist(), "instruction": task.instruction}
        out.append(
            (PointCloud.make(np.round(world, 5)), task.instruction, {**body, "frame": "world"})
        )
    return out


def _install_model(platform: LocalPlatform, preset: str, clients: int) -> tuple[Any, list[str]]:
    """Train the default model on the platform's data, store and promote it; API keys."""
    settings = Settings(database_url=platform.database_url, data_dir=platform.data_dir)
    engine = make_engine(settings.sqlalchemy_url)
    blobs = BlobStore(settings.blob_path)
    cls = model_class("ours")
    config = cls.config_class.quick() if preset == "quick" else cls.config_class()
    try:
        with Session(engine, expire_on_commit=False) as db:
            training = current_training_set(db=db, blobs=blobs, model_name="ours")
            start = time.perf_counter()
            model = create("ours", config).fit(training.dataset)
            print(
                f"trained ours ({preset}) in {time.perf_counter() - start:.0f} s", file=sys.stderr
            )
            version = registry.add_candidate(
                db=db,
                blobs=blobs,
                model=model,
                training={**training.record, "model": "ours"},
                job_id=None,
                parent_id=None,
            )
            registry.promote(db=db, version_id=version.id)
            keys = [
                api_keys.create_api_key(db=db, name=f"robot-{k}", admin=None)[1]
                for k in range(clients)
            ]
            loaded = predictions.LoadedModel(
                version.id, "ours", registry.load_version(blobs=blobs, version=version), {}
            )
    finally:
        engine.dispose()
    return loaded, keys


def _promote_copy(platform: LocalPlatform) -> int:
    """A new version of the serving model (its artefact again), promoted: the swap."""
    settings = Settings(database_url=platform.database_url, data_dir=platform.data_dir)
    engine = make_engine(settings.sqlalchemy_url)
    try:
        with Session(engine, expire_on_commit=False) as db:
            serving = registry.serving_version(db=db)
            assert serving is not None
            copy = registry.add_candidate(
                db=db,
                blobs=BlobStore(settings.blob_path),
                model=registry.load_version(blobs=BlobStore(settings.blob_path), version=serving),
                training=serving.training,
                job_id=None,
                parent_id=serving.id,
            )
            return registry.promote(db=db, version_id=copy.id).id
    finally:
        engine.dispose()


def _inprocess_ms(
    loaded: Any, queries: list[Any], settings: Settings, calls: int
) -> dict[str, float]:
    """``model.predict`` and the whole service function on the same queries, here."""
    prepared = [
        predictions.make_query(
            settings=settings, xyz=cloud.xyz, rgb=None, instruction=text, frame="world", k=1
        )
        for cloud, text, _ in queries
    ]
    frames = [part_frame_from_points(q.cloud.xyz) for q in prepared]
    local = [
        PointCloud.make(f.points_to_part(q.cloud.xyz))
        for f, q in zip(frames, prepared, strict=True)
    ]
    for k in range(10):  # warm-up
        loaded.model.predict(local[k % len(local)], prepared[k % len(prepared)].instruction)
    model_ms, service_ms = np.empty(calls), np.empty(calls)
    for k in range(calls):
        i = k % len(prepared)
        start = time.perf_counter()
        loaded.model.predict(local[i], prepared[i].instruction)
        model_ms[k] = 1000 * (time.perf_counter() - start)
        start = time.perf_counter()
        predictions.predict(loaded, prepared[i])
        service_ms[k] = 1000 * (time.perf_counter() - start)
    return {
        "inprocess_predict_ms_p50": float(np.median(model_ms)),
        "inprocess_predict_ms_p99": float(np.percentile(model_ms, 99)),
        "inprocess_service_ms_p50": float(np.median(service_ms)),
        "inprocess_service_ms_p99": float(np.percentile(service_ms, 99)),
    }


async def _robot(
    client: httpx.AsyncClient,
    key: str,
    body: bytes,
    recorder: Recorder,
    stop_at: float,
    think_s: float,
    rng: random.Random,
) -> None:
    await asyncio.sleep(rng.uniform(0, max(think_s, 0.05)))  # not all at the same instant
    while time.perf_counter() < stop_at:
        start = time.perf_counter()
        try:
            response = await client.post(
                f"{API}/predict",
                content=body,
                headers={"X-API-Key": key, "Content-Type": "application/json"},
            )
        except httpx.HTTPError as error:
            recorder.errors.append(f"{type(error).__name__}: {error}")
            continue
        end = time.perf_counter()
        if response.status_code != 200:
            recorder.errors.append(f"{response.status_code}: {response.text[:200]}")
        else:
            recorder.latencies.append((end, end - start))
            recorder.versions.add(int(response.json()["model_version"]))
        if think_s > 0:
            await asyncio.sleep(rng.expovariate(1 / think_s))


async def _probe(client: httpx.AsyncClient, recorder: Recorder, stop_at: float) -> None:
    while time.perf_counter() < stop_at:
        start = time.perf_counter()
        response = await client.get(f"{API}/utils/health")
        if response.status_code == 200:
            recorder.trivial.append(time.perf_counter() - start)
        await asyncio.sleep(0.1)


async def run_load(
    platform: LocalPlatform, keys: list[str], bodies: list[dict[str, Any]], args: argparse.Namespace
) -> tuple[Recorder, float, float | None]:
    recorder = Recorder()
    # Encoded once: a robot's own work is not the server's (and shares these 2 cores).
    encoded = [json.dumps(body).encode() for body in bodies]
    limits = httpx.Limits(max_connections=len(keys) + 10, max_keepalive_connections=None)
    async with httpx.AsyncClient(base_url=platform.base_url, timeout=60.0, limits=limits) as client:
        start = time.perf_counter()
        stop_at = start + args.duration_s
        rng = random.Random(args.seed)
        tasks = [
            asyncio.create_task(_robot(client, key, body, recorder, stop_at, args.think_s, rng))
            for key, body in zip(keys, encoded, strict=True)
        ]
        tasks.append(asyncio.create_task(_probe(client, recorder, stop_at)))
        swapped_at = None
        if args.swap:
            await asyncio.sleep(args.duration_s / 2)
            swapped_at = time.perf_counter()
            await asyncio.to_thread(_promote_copy, platform)
        await asyncio.gather(*tasks)
        wall = time.perf_counter() - start
    return recorder, wall, swapped_at


def _row(name: str, count: int, p50: float | None, p99: float) -> None:
    median = "" if p50 is None else f"{p50:.2f}"
    print(f"{name:26} {count:8d} {median:>8} {p99:8.2f}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--clients", type=int, default=50, help="concurrent robots")
    parser.add_argument("--duration-s", type=float, default=30.0)
    parser.add_argument(
        "--think-s", type=float, default=1.0, help="mean pause between a robot's requests"
    )
    parser.add_argument("--preset", choices=["default", "quick"], default="default")
    parser.add_argument("--no-swap", dest="swap", action="store_false", help="no promotion")
    parser.add_argument("--calls", type=int, default=500, help="in-process predict calls")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)  # as `robobarista serve` predicts (and a worker trains)
    settings = {
        "ROBOBARISTA_WEBAPP_DIR": "/nonexistent",  # the API only
        # the per-address limit of the whole API would count every robot on 127.0.0.1 as
        # one caller; each robot's own key is limited by PREDICT_LIMITS_PER_KEY
        "ROBOBARISTA_RATE_LIMIT_PER_MINUTE": "0",
        # and so would the bound on connections per address (a connection per robot)
        "ROBOBARISTA_MAX_CONNECTIONS_PER_ADDRESS": "0",
        "ROBOBARISTA_MODEL_POLL_S": "2",
    }
    queries = _queries(args.clients, args.seed)
    with LocalPlatform(demo=True, settings=settings) as platform:
        loaded, keys = _install_model(platform, args.preset, args.clients)
        deadline = time.monotonic() + 60
        while httpx.get(f"{platform.base_url}{API}/predict/status").json()["status"] != "serving":
            if time.monotonic() > deadline:
                raise RuntimeError(f"the model never served:\n{platform.log_tail()}")
            time.sleep(0.2)
        cpu_before = platform.cpu_seconds()
        recorder, wall, swapped_at = asyncio.run(
            run_load(platform, keys, [body for _, _, body in queries], args)
        )
        server_cpu = platform.cpu_seconds() - cpu_before
    inprocess = _inprocess_ms(loaded, queries, Settings(), args.calls)
    ms = np.array([seconds for _, seconds in recorder.latencies]) * 1000
    trivial = np.array(recorder.trivial) * 1000
    summary: dict[str, Any] = {
        "clients": args.clients,
        "points_per_cloud": POINTS,
        "think_s": args.think_s,
        "model": f"ours ({args.preset})",
        "requests": len(ms),
        "rate_per_s": round(len(ms) / wall, 1),
        "p50_ms": round(float(np.median(ms)), 2),
        "p90_ms": round(float(np.percentile(ms, 90)), 2),
        "p99_ms": round(float(np.percentile(ms, 99)), 2),
        "max_ms": round(float(ms.max()), 2),
        "errors": len(recorder.errors),
        "health_p99_ms": round(float(np.percentile(trivial, 99)), 2),
        # What the machine's load cannot change: the server's CPU per answered request.
        "server_cpu_ms_per_request": round(1000 * server_cpu / max(len(ms), 1), 2),
        **{k: round(v, 3) for k, v in inprocess.items()},
        "versions_seen": sorted(recorder.versions),
    }
    if swapped_at is not None:
        near = np.array([s for end, s in recorder.latencies if abs(end - swapped_at) <= 2]) * 1000
        summary["swap_requests"] = len(near)
        summary["swap_p99_ms"] = round(float(np.percentile(near, 99)), 2) if len(near) else None
    print(f"{args.clients} robots, {POINTS} points a cloud, think {args.think_s} s, {wall:.1f} s")
    print(
        f"the server used {server_cpu:.1f} s of CPU: "
        f"{summary['server_cpu_ms_per_request']:.1f} ms a request"
    )
    print(f"{'':26} {'requests':>8} {'p50 ms':>8} {'p99 ms':>8}")
    _row("POST /predict", len(ms), summary["p50_ms"], summary["p99_ms"])
    if swapped_at is not None and summary["swap_p99_ms"] is not None:
        _row("  within 2 s of the swap", summary["swap_requests"], None, summary["swap_p99_ms"])
    _row("GET /utils/health", len(trivial), float(np.median(trivial)), summary["health_p99_ms"])
    for name, what in (("model.predict", "predict"), ("the service function", "service")):
        p50, p99 = inprocess[f"inprocess_{what}_ms_p50"], inprocess[f"inprocess_{what}_ms_p99"]
        _row(f"{name}, in process", args.calls, p50, p99)
    for error in recorder.errors[:5]:
        print(f"error: {error}", file=sys.stderr)
    print(json.dumps(summary))
    return 0 if not recorder.errors else 1


if __name__ == "__main__":
    sys.exit(main())
