"""A flood of session entries against honest workers, on the real server.

Starts the real platform (``robobarista serve --demo``, uvicorn, one process, SQLite)
with the trusted proxy header on (``X-Forwarded-For``: each simulated client names
its address, as behind a reverse proxy), then at once:

- the flood: ``--flood`` entries in ``--flood-s`` seconds from ``--flood-addresses``
  address(es) (default one), none keeping a cookie — half with the public invite link,
  half with made-up MTurk ids (no secret at all) — each trying to open a session that
  reserves ten tasks;
- ``--honest`` workers with distinct addresses, each with a personal invite link,
  arriving over the same seconds and going through their whole session (the
  tutorial and every assignment: fetch, a short edit, submit), then completing it.

Before the fix, such a flood reserved every task for two hours and the honest workers
were refused (409 "no task is left"). The LAST stdout line is one JSON object:
``honest_completed``, ``honest_refused``, ``flood_sessions_created``,
``flood_refused`` (429), ...

    python benchmarks/flood.py [--flood 500] [--flood-s 10] [--honest 50]
                               [--flood-addresses 1] [--think-s 1]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import random
import sys
import time
import uuid
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import httpx2 as httpx
from crowd_load import STARTUP_TIMEOUT_S

from server.harness import FORWARDED_HEADER, LocalPlatform, simulated_address

API = "/api/v1"
MTURK_SANDBOX = "https://workersandbox.mturk.com"


@dataclass
class Tally:
    flood: Counter[int] = field(default_factory=Counter)  # status code → entries
    honest_completed: int = 0
    honest_refused: list[str] = field(default_factory=list)
    honest_demonstrations: int = 0
    flood_done_s: float = 0.0
    honest_done_s: list[float] = field(default_factory=list)


async def flood(
    client: httpx.AsyncClient, invite: str, tally: Tally, args: argparse.Namespace
) -> None:
    start = time.perf_counter()

    async def one(i: int) -> None:
        await asyncio.sleep(i * args.flood_s / args.flood)
        address = simulated_address(i % args.flood_addresses, network=1)
        if i % 2:
            body: dict[str, Any] = {
                "marketplace": "mturk",
                "assignmentId": f"FLOOD-{uuid.uuid4().hex[:12]}",
                "hitId": "HIT-FLOOD",
                "workerId": f"WFLOOD{uuid.uuid4().hex[:10]}",
                "turkSubmitTo": MTURK_SANDBOX,
            }
        else:
            body = {"marketplace": "invite", "invite": invite}
        try:
            response = await client.post(
                f"{API}/sessions", json=body, headers={FORWARDED_HEADER: address}
            )
            tally.flood[response.status_code] += 1
        except httpx.HTTPError:
            tally.flood[0] += 1

    await asyncio.gather(*(one(i) for i in range(args.flood)))
    tally.flood_done_s = time.perf_counter() - start


async def honest_worker(
    index: int, client: httpx.AsyncClient, invite: str, tally: Tally, args: argparse.Namespace
) -> None:
    rng = random.Random(args.seed * 7919 + index)
    await asyncio.sleep(rng.uniform(0, args.flood_s))
    start = time.perf_counter()
    address = {FORWARDED_HEADER: simulated_address(index)}

    def refuse(what: str, response: httpx.Response) -> None:
        tally.honest_refused.append(f"{what}: {response.status_code} {response.text[:120]}")

    entry = await client.post(
        f"{API}/sessions",
        params={"bearer": "true"},
        json={"marketplace": "invite", "invite": invite},
        headers=address,
    )
    if entry.status_code != 200:
        refuse("enter", entry)
        return
    body = entry.json()
    headers = {"Authorization": f"Bearer {body['token']}", **address}
    for item in body["session"]["assignments"]:
        payload = await client.get(f"{API}/assignments/{item['id']}", headers=headers)
        if payload.status_code != 200:
            refuse("fetch", payload)
            return
        await asyncio.sleep(rng.expovariate(1 / args.think_s))
        seed = payload.json()["seed"]["waypoints"]
        moved = [
            {**w, "translation": [x + rng.uniform(-0.01, 0.01) for x in w["translation"]]}
            for w in seed
        ]
        submitted = await client.post(
            f"{API}/assignments/{item['id']}/demonstration",
            json={
                "idempotency_key": uuid.uuid4().hex,
                "waypoints": moved,
                "stats": {"duration_s": args.think_s, "edit_count": 2},
            },
            headers=headers,
        )
        if submitted.status_code != 201:
            refuse("submit", submitted)
            return
        tally.honest_demonstrations += 1
    done = await client.post(f"{API}/sessions/{body['session']['id']}/complete", headers=headers)
    if done.status_code != 200:
        refuse("complete", done)
        return
    tally.honest_completed += 1
    tally.honest_done_s.append(time.perf_counter() - start)


async def run(platform: LocalPlatform, args: argparse.Namespace) -> Tally:
    tally = Tally()
    public = platform.invite("open-study")
    personal = platform.personal_invites("open-study", [f"honest-{i}" for i in range(args.honest)])
    limits = httpx.Limits(max_connections=args.honest + 100, max_keepalive_connections=None)
    async with httpx.AsyncClient(
        base_url=platform.base_url, timeout=120.0, limits=limits
    ) as client:
        await asyncio.gather(
            flood(client, public, tally, args),
            *(honest_worker(i, client, personal[i], tally, args) for i in range(args.honest)),
        )
    return tally


def reservations(platform: LocalPlatform) -> dict[str, int]:
    """Sessions and open task assignments of the flood and of the honest workers."""
    rows = platform.query(
        "SELECT CASE WHEN w.external_id LIKE 'open-study:honest-%' THEN 'honest' "
        "ELSE 'flood' END, count(DISTINCT s.id), "
        "sum(CASE WHEN a.status = 'open' AND a.kind = 'task' THEN 1 ELSE 0 END) "
        "FROM sessions s JOIN workers w ON s.worker_id = w.id "
        "JOIN assignments a ON a.session_id = s.id GROUP BY 1"
    )
    out: dict[str, int] = {}
    for who, sessions, open_tasks in rows:
        out[f"{who}_sessions"] = int(sessions)
        out[f"{who}_open_task_assignments"] = int(open_tasks or 0)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--flood", type=int, default=500, help="session entries of the flood")
    parser.add_argument("--flood-s", type=float, default=10.0, help="over this many seconds")
    parser.add_argument(
        "--flood-addresses", type=int, default=1, help="client addresses the flood comes from"
    )
    parser.add_argument("--honest", type=int, default=50, help="honest workers")
    parser.add_argument("--think-s", type=float, default=1.0, help="mean edit time, seconds")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    settings = {
        "ROBOBARISTA_WEBAPP_DIR": "/nonexistent",
        "ROBOBARISTA_FORWARDED_HEADER": FORWARDED_HEADER,
    }
    with LocalPlatform(
        demo=True, settings=settings, startup_timeout_s=STARTUP_TIMEOUT_S
    ) as platform:
        start = time.perf_counter()
        tally = asyncio.run(run(platform, args))
        wall = time.perf_counter() - start
        held = reservations(platform)
    created = tally.flood[200]
    summary: dict[str, Any] = {
        "flood_entries": args.flood,
        "flood_s": args.flood_s,
        "flood_addresses": args.flood_addresses,
        "honest_workers": args.honest,
        "honest_completed": tally.honest_completed,
        "honest_refused": len(tally.honest_refused),
        "honest_demonstrations": tally.honest_demonstrations,
        "flood_sessions_created": created,
        "flood_refused": tally.flood[429],
        "flood_other": {str(k): v for k, v in tally.flood.items() if k not in (200, 429)},
        "flood_sent_s": round(tally.flood_done_s, 1),
        "honest_session_p50_s": round(sorted(tally.honest_done_s)[len(tally.honest_done_s) // 2], 1)
        if tally.honest_done_s
        else None,
        **held,
        "wall_s": round(wall, 1),
    }
    print(
        f"flood: {args.flood} entries in {args.flood_s:.0f} s from {args.flood_addresses} "
        f"address(es): {created} sessions created, {tally.flood[429]} refused (429)"
    )
    print(
        f"honest: {tally.honest_completed} of {args.honest} completed their sessions "
        f"({tally.honest_demonstrations} demonstrations), {len(tally.honest_refused)} refused"
    )
    for reason in tally.honest_refused[:5]:
        print(f"  refused: {reason}", file=sys.stderr)
    print(json.dumps(summary))
    return 0 if tally.honest_completed == args.honest else 1


if __name__ == "__main__":
    raise SystemExit(main())
