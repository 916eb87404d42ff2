"""Load test of the crowd API: N simulated workers through whole sessions, under uvicorn.

Starts the real platform (``robobarista serve --demo``: migrations, the default
synthetic dataset, uvicorn on 127.0.0.1, one process) on a throw-away data folder,
then runs ``--workers`` concurrent simulated workers (arriving evenly over ``--ramp-s``,
as when a batch of HITs is published), each through a whole session:
enter with its personal invite link, then for the tutorial and every assignment fetch
the payload and the scene, "edit" for a think time drawn from an exponential with mean
``--think-s`` (a real worker edits for minutes; the mean is shortened so a run
takes a minute), submit the seeded trajectory slightly moved, and finally complete
the session. ``--retry-share`` of the submissions are sent twice with the same
idempotency key, as a browser whose first answer was lost would. Each worker has its
own client address (named in the trusted proxy's header, as behind a reverse proxy),
so the per-address limits apply to each as to a real worker.

A request that gets no answer (connection refused or cut) is retried with backoff,
the very same request (a submission with its idempotency key), for up to
``--retry-s``, as the editor does. With ``--kill-at S`` the server is killed with
SIGKILL S seconds into the run and started again on the same data folder and port;
the workers ride it out by those retries.

A probe requests the trivial endpoint (``/utils/health``) every 100 ms meanwhile,
so each endpoint's latency is also given as a ratio to it on the same server
under the same load.

After the run the database is read directly: every acknowledged submission must
be stored exactly once. The table goes to stdout; the LAST line is one JSON
object (``workers``, ``p99_ms_fetch``, ``p99_ms_submit``, ``acknowledged``,
``stored``, ``duplicates``, ``lost``, ``killed_at_s``, ``downtime_s``, ...).

    python benchmarks/api_load.py [--workers 200] [--think-s 15] [--ramp-s 60]
                                  [--retry-share 0.1] [--kill-at 15]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx2 as httpx
import sqlalchemy as sa
from crowd_load import (
    STARTUP_TIMEOUT_S,
    Recorder,
    percentiles_ms,
    probe_trivial,
    simulated_worker,
)

from server.harness import FORWARDED_HEADER, LocalPlatform, simulated_address


@dataclass
class Kill:
    """When the server was killed (seconds into the run) and how long it was down."""

    at_s: float | None = None
    downtime_s: float | None = None


async def kill_and_restart(platform: LocalPlatform, at_s: float, kill: Kill) -> None:
    await asyncio.sleep(at_s)
    start = time.perf_counter()
    platform.kill()
    kill.at_s = at_s
    print(f"killed the server (SIGKILL) at {at_s:.0f} s; restarting", file=sys.stderr)
    await asyncio.to_thread(platform.restart)
    kill.downtime_s = time.perf_counter() - start
    print(f"serving again after {kill.downtime_s:.1f} s", file=sys.stderr)


async def run_load(
    platform: LocalPlatform, invites: list[str], args: argparse.Namespace
) -> tuple[Recorder, float, Kill]:
    recorder = Recorder()
    kill = Kill()
    limits = httpx.Limits(max_connections=args.workers + 10, max_keepalive_connections=None)
    async with httpx.AsyncClient(base_url=platform.base_url, timeout=60.0, limits=limits) as client:
        stop = asyncio.Event()
        probe = asyncio.create_task(probe_trivial(client, recorder, stop))
        killer = (
            asyncio.create_task(kill_and_restart(platform, args.kill_at, kill))
            if args.kill_at is not None
            else None
        )
        start = time.perf_counter()
        cpu = platform.cpu_seconds()
        await asyncio.gather(
            *(
                simulated_worker(
                    i, client, invites[i], recorder, args, {FORWARDED_HEADER: simulated_address(i)}
                )
                for i in range(args.workers)
            )
        )
        wall = time.perf_counter() - start
        recorder.server_cpu_s = platform.cpu_seconds() - cpu
        stop.set()
        await probe
        if killer is not None:
            await killer
    return recorder, wall, kill


def stored_submissions(database_url: str) -> dict[str, int]:
    """Rows of crowd demonstrations made through assignments, per idempotency key."""
    engine = sa.create_engine(database_url)
    try:
        with engine.connect() as connection:
            rows = connection.execute(
                sa.text(
                    "SELECT idempotency_key, count(*) FROM crowd_demonstrations "
                    "WHERE assignment_id IS NOT NULL GROUP BY idempotency_key"
                )
            ).all()
    finally:
        engine.dispose()
    return {str(key): int(n) for key, n in rows}


def report(
    recorder: Recorder, wall: float, kill: Kill, args: argparse.Namespace, database_url: str
) -> int:
    trivial_p50, trivial_p99 = percentiles_ms(recorder.latencies["trivial"])
    print(
        f"{args.workers} simulated workers arriving over {args.ramp_s} s, think time "
        f"{args.think_s} s, wall {wall:.1f} s"
    )
    print(f"{'endpoint':10} {'requests':>8} {'req/s':>7} {'p50 ms':>8} {'p99 ms':>8} "
          f"{'p50/trivial':>11} {'p99/trivial':>11}")  # fmt: skip
    summary: dict[str, Any] = {
        "workers": args.workers,
        "think_s": args.think_s,
        "ramp_s": args.ramp_s,
    }
    for endpoint in ("enter", "fetch", "scene", "submit", "complete", "trivial"):
        values = recorder.latencies[endpoint]
        if not values:
            continue
        p50, p99 = percentiles_ms(values)
        print(
            f"{endpoint:10} {len(values):8d} {len(values) / wall:7.1f} {p50:8.1f} {p99:8.1f} "
            f"{p50 / trivial_p50:11.2f} {p99 / trivial_p99:11.2f}"
        )
        summary[f"p50_ms_{endpoint}"] = round(p50, 2)
        summary[f"p99_ms_{endpoint}"] = round(p99, 2)
        summary[f"p99_ratio_{endpoint}"] = round(p99 / trivial_p99, 2)
    requests = sum(len(v) for k, v in recorder.latencies.items() if k != "trivial")
    summary["throughput_rps"] = round(requests / wall, 1)
    # CPU of the server per answered request (the probe's included; with --kill-at, also
    # the restart's start-up): little changed by other load on a shared machine
    answered = sum(len(v) for v in recorder.latencies.values())
    summary["server_cpu_ms_per_request"] = round(recorder.server_cpu_s / answered * 1000, 2)

    per_key = stored_submissions(database_url)
    acknowledged = recorder.acknowledged
    stored = sum(1 for key in acknowledged if per_key.get(key, 0) >= 1)
    lost = len(acknowledged) - stored
    duplicates = sum(n - 1 for n in per_key.values() if n > 1)
    # stored although the client saw no answer (it gave up waiting): not lost, not acked
    unacknowledged = sum(1 for key in per_key if key not in acknowledged)
    errors = {k: len(v) for k, v in recorder.errors.items() if v}
    transport = {k: len(v) for k, v in recorder.transport_errors.items() if v}
    for endpoint, messages in recorder.transport_errors.items():
        if messages:
            print(
                f"no answer at {endpoint}: {len(messages)} attempts, e.g. {messages[0]}",
                file=sys.stderr,
            )
    for endpoint, messages in recorder.errors.items():
        if messages:
            print(f"errors at {endpoint}: {len(messages)}, e.g. {messages[0]}", file=sys.stderr)
    summary.update(
        acknowledged=len(acknowledged),
        stored=stored,
        duplicates=duplicates,
        lost=lost,
        stored_unacknowledged=unacknowledged,
        retries_answered_same=recorder.retries_answered_same,
        transport_retries=recorder.transport_retries,
        sessions_completed=recorder.sessions_completed,
        killed_at_s=kill.at_s,
        downtime_s=None if kill.downtime_s is None else round(kill.downtime_s, 1),
        errors=errors,
        transport_errors=transport,
        wall_s=round(wall, 1),
    )
    print(
        f"acknowledged {len(acknowledged)}, stored {stored}, "
        f"duplicates {duplicates}, lost {lost}; {recorder.sessions_completed} sessions completed"
    )
    print(json.dumps(summary))
    finished = recorder.sessions_completed == args.workers
    return 0 if duplicates == 0 and lost == 0 and not errors and finished else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--workers", type=int, default=200, help="concurrent simulated workers")
    parser.add_argument("--think-s", type=float, default=15.0, help="mean editing time, seconds")
    parser.add_argument(
        "--ramp-s", type=float, default=60.0, help="workers arrive evenly over this time"
    )
    parser.add_argument("--retry-share", type=float, default=0.1, help="submissions sent twice")
    parser.add_argument(
        "--rate-limit-storage", help="ROBOBARISTA_RATE_LIMIT_STORAGE (default: auto)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--retry-s", type=float, default=120.0, help="how long a request without answer is retried"
    )
    parser.add_argument(
        "--kill-at", type=float, help="kill -9 the server this many seconds in, then restart it"
    )
    parser.add_argument("--server-log", type=Path, help="keep the server's log in this file")
    args = parser.parse_args(argv)

    settings = {
        "ROBOBARISTA_WEBAPP_DIR": "/nonexistent",  # the API only
        # the demo set already holds ~5 crowd demonstrations per task: room for all
        "ROBOBARISTA_TARGET_DEMONSTRATIONS_PER_TASK": "30",
        # each simulated worker names its own address, as a reverse proxy would
        "ROBOBARISTA_FORWARDED_HEADER": FORWARDED_HEADER,
        **({"ROBOBARISTA_RATE_LIMIT_STORAGE": args.rate_limit_storage}
           if args.rate_limit_storage else {}),
    }  # fmt: skip
    platform = LocalPlatform(
        demo=True, settings=settings, log_path=args.server_log, startup_timeout_s=STARTUP_TIMEOUT_S
    )
    with platform:
        invites = platform.personal_invites("load", [f"load-{i}" for i in range(args.workers)])
        recorder, wall, kill = asyncio.run(run_load(platform, invites, args))
        if recorder.errors:
            print("server log (last lines):", platform.log_tail(), sep="\n", file=sys.stderr)
        return report(recorder, wall, kill, args, platform.database_url)


if __name__ == "__main__":
    raise SystemExit(main())
