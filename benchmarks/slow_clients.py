"""Slow clients against honest workers, on the real server.

Starts the real platform (``robobarista serve --demo``: uvicorn, one process, SQLite)
with its embedded defaults — no proxy in front: each client connects from an address
of its own (127.x.y.z, all of which reach the loopback) — and at once:

- ``--slow`` slow connections from ``--slow-addresses`` address(es), of four kinds in
  turn: a partial body (an entry's head with ``Content-Length: 100``, then ``{``, then
  nothing: the attack of issue 24.1), a dribbled body (a byte every ``--dribble-s``,
  inside the idle deadline), a partial head, a dribbled head. Each one, when the
  server closes it, connects again at once, until the honest workers are done;
- ``--workers`` honest workers, each from an address of its own, arriving over
  ``--ramp-s``, each through a whole session as in ``api_load.py`` (enter, the
  tutorial and 10 assignments: fetch, scene, an edit of ``--think-s`` on average,
  submit; then complete);
- a probe of ``/utils/health`` every 100 ms.

Before the fix two such connections held both slots of the app and nothing answered.
The LAST stdout line is one JSON object: ``honest_completed``, ``honest_p99_ms`` (every
request of the honest workers), ``health_p99_ms``, ``slow_connections_closed`` (by the
server), ``slow_answered_408``, ...; the goal: honest p99 under 500 ms and every
honest worker through.

    python benchmarks/slow_clients.py [--workers 20] [--slow 20] [--think-s 2]
                                      [--ramp-s 10] [--dribble-s 2] [--slow-addresses 1]
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import itertools
import json
import sys
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from typing import Any

import httpx2 as httpx
from crowd_load import (
    STARTUP_TIMEOUT_S,
    Recorder,
    percentiles_ms,
    probe_trivial,
    simulated_worker,
)

from server.harness import LocalPlatform

#: The head of an entry whose body never comes whole.
ENTRY_HEAD = (
    b"POST /api/v1/sessions HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
    b"Content-Length: 100\r\n\r\n"
)
SLOW_HEAD = b"GET /api/v1/utils/health HTTP/1.1\r\nHost: x\r\n" + b"X-Slow: a\r\n" * 200
KINDS = ("partial body", "dribbled body", "partial head", "dribbled head")
HONEST_P99_GOAL_MS = 500.0


@dataclass
class SlowTally:
    opened: int = 0
    closed_by_server: Counter[str] = field(default_factory=Counter)  # per kind
    answered: Counter[str] = field(default_factory=Counter)  # status line → count
    held_s: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))


def honest_address(index: int) -> str:
    return f"127.0.1.{index + 1}"


def slow_address(index: int) -> str:
    return f"127.0.2.{index + 1}"


async def _misbehave(kind: str, writer: asyncio.StreamWriter, dribble_s: float) -> None:
    """Send what ``kind`` sends, then nothing (or a byte every ``dribble_s``)."""
    if kind == "partial body":
        writer.write(ENTRY_HEAD + b"{")
        await writer.drain()
        return
    if kind == "partial head":
        writer.write(SLOW_HEAD[:60])
        await writer.drain()
        return
    if kind == "dribbled body":
        writer.write(ENTRY_HEAD)
        data = b"{" + b" " * 99
    else:
        data = SLOW_HEAD
    for byte in data:
        writer.write(bytes([byte]))
        await writer.drain()
        await asyncio.sleep(dribble_s)


async def slow_client(
    index: int, port: int, tally: SlowTally, stop: asyncio.Event, args: argparse.Namespace
) -> None:
    kind = KINDS[index % len(KINDS)]
    source = slow_address(index % args.slow_addresses)
    while not stop.is_set():
        try:
            reader, writer = await asyncio.open_connection(
                "127.0.0.1", port, local_addr=(source, 0)
            )
        except OSError:
            await asyncio.sleep(0.1)
            continue
        tally.opened += 1
        start = time.perf_counter()
        sender = asyncio.create_task(_misbehave(kind, writer, args.dribble_s))
        answer = asyncio.create_task(reader.read(65536))
        stopping = asyncio.create_task(stop.wait())
        await asyncio.wait({answer, stopping}, return_when=asyncio.FIRST_COMPLETED)
        sender.cancel()
        stopping.cancel()
        if answer.done():
            with contextlib.suppress(OSError, asyncio.CancelledError):
                data = answer.result()
                line = data.split(b"\r\n", 1)[0].decode("latin-1") if data else "closed"
                tally.answered[line] += 1
                tally.closed_by_server[kind] += 1
                tally.held_s[kind].append(time.perf_counter() - start)
        else:
            answer.cancel()
        writer.close()
        with contextlib.suppress(OSError):
            await writer.wait_closed()
        await asyncio.sleep(0.05)  # then again


async def run(
    platform: LocalPlatform, invites: list[str], args: argparse.Namespace
) -> tuple[Recorder, SlowTally, float]:
    recorder, tally = Recorder(), SlowTally()
    stop = asyncio.Event()  # the honest workers are done
    slow = [
        asyncio.create_task(slow_client(i, platform.port, tally, stop, args))
        for i in range(args.slow)
    ]
    await asyncio.sleep(1.0)  # the slow connections are in place first
    clients = [
        httpx.AsyncClient(
            base_url=platform.base_url,
            timeout=60.0,
            transport=httpx.AsyncHTTPTransport(local_address=address),
        )
        for address in itertools.chain(
            (honest_address(i) for i in range(args.workers)), ["127.0.3.1"]
        )
    ]
    probe = asyncio.create_task(probe_trivial(clients[-1], recorder, stop))
    start = time.perf_counter()
    try:
        await asyncio.wait_for(
            asyncio.gather(
                *(
                    simulated_worker(i, clients[i], invites[i], recorder, args)
                    for i in range(args.workers)
                )
            ),
            timeout=args.timeout_s,
        )
    except TimeoutError:
        print(f"the honest workers were not done in {args.timeout_s:.0f} s", file=sys.stderr)
    wall = time.perf_counter() - start
    stop.set()
    await probe
    await asyncio.gather(*slow)
    for client in clients:
        await client.aclose()
    return recorder, tally, wall


def summary_of(
    recorder: Recorder, tally: SlowTally, wall: float, args: argparse.Namespace
) -> dict[str, Any]:
    honest = [v for k, values in recorder.latencies.items() if k != "trivial" for v in values]
    honest_p50, honest_p99 = percentiles_ms(honest) if honest else (float("nan"),) * 2
    health_p50, health_p99 = percentiles_ms(recorder.latencies["trivial"])
    return {
        "workers": args.workers,
        "slow_connections": args.slow,
        "slow_addresses": args.slow_addresses,
        "think_s": args.think_s,
        "honest_completed": recorder.sessions_completed,
        "honest_requests": len(honest),
        "honest_p50_ms": round(honest_p50, 1),
        "honest_p99_ms": round(honest_p99, 1),
        "health_p50_ms": round(health_p50, 1),
        "health_p99_ms": round(health_p99, 1),
        "slow_connections_opened": tally.opened,
        "slow_connections_closed": sum(tally.closed_by_server.values()),
        "slow_closed_per_kind": dict(tally.closed_by_server),
        "slow_held_s_max_per_kind": {k: round(max(v), 1) for k, v in tally.held_s.items()},
        "slow_answered_408": sum(n for line, n in tally.answered.items() if " 408 " in line),
        "slow_answers": dict(tally.answered),
        "honest_errors": {k: len(v) for k, v in recorder.errors.items() if v},
        "honest_transport_errors": {k: len(v) for k, v in recorder.transport_errors.items() if v},
        "wall_s": round(wall, 1),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--workers", type=int, default=20, help="honest simulated workers")
    parser.add_argument("--slow", type=int, default=20, help="slow connections held open")
    parser.add_argument("--slow-addresses", type=int, default=1, help="addresses they come from")
    parser.add_argument("--think-s", type=float, default=2.0, help="mean editing time, seconds")
    parser.add_argument("--ramp-s", type=float, default=10.0, help="honest arrivals over this")
    parser.add_argument("--dribble-s", type=float, default=2.0, help="between dribbled bytes")
    parser.add_argument("--retry-s", type=float, default=30.0, help="retry of an unanswered one")
    parser.add_argument("--timeout-s", type=float, default=300.0, help="the honest ones' bound")
    parser.add_argument("--seed", type=int, default=0)
    parser.set_defaults(retry_share=0.0)  # simulated_worker's: no submission sent twice
    args = parser.parse_args(argv)

    settings = {
        "ROBOBARISTA_WEBAPP_DIR": "/nonexistent",  # the API only
        # the demo set already holds ~5 crowd demonstrations per task: room for all
        "ROBOBARISTA_TARGET_DEMONSTRATIONS_PER_TASK": "30",
    }
    with LocalPlatform(
        demo=True, settings=settings, startup_timeout_s=STARTUP_TIMEOUT_S
    ) as platform:
        invites = platform.personal_invites("slow", [f"slow-{i}" for i in range(args.workers)])
        recorder, tally, wall = asyncio.run(run(platform, invites, args))
        if recorder.errors or recorder.transport_errors:
            print("server log (last lines):", platform.log_tail(), sep="\n", file=sys.stderr)
    summary = summary_of(recorder, tally, wall, args)
    for endpoint, messages in {**recorder.errors, **recorder.transport_errors}.items():
        if messages:
            print(f"errors at {endpoint}: {len(messages)}, e.g. {messages[0]}", file=sys.stderr)
    print(
        f"{args.slow} slow connections ({summary['slow_connections_closed']} closed by the "
        f"server, {summary['slow_answered_408']} of them with 408) against {args.workers} "
        f"honest workers: {summary['honest_completed']} completed, honest p99 "
        f"{summary['honest_p99_ms']} ms, health p99 {summary['health_p99_ms']} ms"
    )
    print(json.dumps(summary))
    met = (
        summary["honest_completed"] == args.workers
        and summary["honest_p99_ms"] < HONEST_P99_GOAL_MS
    )
    return 0 if met else 1


if __name__ == "__main__":
    raise SystemExit(main())
