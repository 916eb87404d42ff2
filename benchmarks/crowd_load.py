"""The simulated crowd workers of the load benchmarks (``api_load.py``, ``slow_clients.py``).

``Recorder`` times each request per endpoint and retries one that got no answer;
``simulated_worker`` goes through a whole session (enter with a personal invite, the
tutorial and every assignment: fetch, scene, an edit, submit, then complete);
``probe_trivial`` times ``/utils/health`` meanwhile.
"""

from __future__ import annotations

import argparse
import asyncio
import itertools
import random
import time
import uuid
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any

import httpx2 as httpx
import numpy as np

API = "/api/v1"
#: How long the benchmarks wait for ``serve --demo`` to be healthy: importing the demo set
#: takes minutes on a loaded shared machine (the harness' default is 3).
STARTUP_TIMEOUT_S = 900


@dataclass
class Recorder:
    """Latencies (seconds) per endpoint, and what the server acknowledged."""

    latencies: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    errors: dict[str, list[str]] = field(default_factory=lambda: defaultdict(list))
    transport_errors: dict[str, list[str]] = field(default_factory=lambda: defaultdict(list))
    acknowledged: dict[str, str] = field(default_factory=dict)  # idempotency key -> uuid
    retries_answered_same: int = 0
    transport_retries: int = 0
    sessions_completed: int = 0
    server_cpu_s: float = 0.0

    async def call(
        self,
        client: httpx.AsyncClient,
        endpoint: str,
        method: str,
        url: str,
        *,
        retry_s: float = 0.0,
        **kwargs: Any,
    ) -> httpx.Response | None:
        """One request; without an answer, the same request again (backing off) for up to
        ``retry_s``. Latency is that of the attempt that was answered."""
        deadline = time.monotonic() + retry_s
        for attempt in itertools.count():
            start = time.perf_counter()
            try:
                response = await client.request(method, url, **kwargs)
            except httpx.TransportError as error:  # no answer: try the same again
                self.transport_errors[endpoint].append(f"{type(error).__name__}: {error}")
                if time.monotonic() >= deadline:
                    return None
                self.transport_retries += 1
                await asyncio.sleep(min(2.0, 0.05 * 2**attempt))
                continue
            except httpx.HTTPError as error:
                self.errors[endpoint].append(f"{type(error).__name__}: {error}")
                return None
            self.latencies[endpoint].append(time.perf_counter() - start)
            if response.status_code >= 400:
                self.errors[endpoint].append(f"{response.status_code}: {response.text[:200]}")
                return None
            return response
        raise AssertionError("unreachable")


def _moved(waypoints: list[dict[str, Any]], rng: random.Random) -> list[dict[str, Any]]:
    """The seeded trajectory with every waypoint moved up to 1 cm, as a small edit."""
    return [
        {
            "gripper": w["gripper"],
            "translation": [x + rng.uniform(-0.01, 0.01) for x in w["translation"]],
            "rotation": w["rotation"],
        }
        for w in waypoints
    ]


async def simulated_worker(
    index: int,
    client: httpx.AsyncClient,
    invite: str,
    recorder: Recorder,
    args: argparse.Namespace,
    address: dict[str, str] | None = None,
) -> None:
    """One worker's whole session (``args``: ``seed``, ``ramp_s``, ``think_s``,
    ``retry_s``, ``retry_share``); ``address``: headers that name its client address
    (the trusted proxy's), if its connections do not come from an address of its own."""
    rng = random.Random(args.seed * 100_003 + index)
    await asyncio.sleep(rng.uniform(0, args.ramp_s))  # arrivals spread over the ramp
    address = address or {}
    retry = args.retry_s
    entry = await recorder.call(
        client,
        "enter",
        "POST",
        f"{API}/sessions",
        params={"bearer": "true"},
        json={"marketplace": "invite", "invite": invite},
        headers=address,
        retry_s=retry,
    )
    if entry is None:
        return
    body = entry.json()
    headers = {"Authorization": f"Bearer {body['token']}", **address}
    session = body["session"]
    for summary in session["assignments"]:
        aid = summary["id"]
        fetched = await recorder.call(
            client, "fetch", "GET", f"{API}/assignments/{aid}", headers=headers, retry_s=retry
        )
        if fetched is None:
            return
        payload = fetched.json()
        await recorder.call(
            client,
            "scene",
            "GET",
            f"{API}/assignments/{aid}/scene.ply?lod=0",
            headers=headers,
            retry_s=retry,
        )
        await asyncio.sleep(rng.expovariate(1 / args.think_s))
        key = uuid.uuid4().hex
        demo = {
            "idempotency_key": key,
            "waypoints": _moved(payload["seed"]["waypoints"], rng),
            "stats": {"duration_s": args.think_s, "edit_count": 3},
        }
        url = f"{API}/assignments/{aid}/demonstration"
        submitted = await recorder.call(
            client, "submit", "POST", url, json=demo, headers=headers, retry_s=retry
        )
        if submitted is None:
            return
        recorder.acknowledged[key] = submitted.json()["uuid"]
        if rng.random() < args.retry_share:  # the answer was "lost": the browser sends it again
            again = await recorder.call(
                client, "submit", "POST", url, json=demo, headers=headers, retry_s=retry
            )
            if again is not None and again.json()["uuid"] == recorder.acknowledged[key]:
                recorder.retries_answered_same += 1
    done = await recorder.call(
        client,
        "complete",
        "POST",
        f"{API}/sessions/{session['id']}/complete",
        headers=headers,
        retry_s=retry,
    )
    if done is not None and done.json().get("completion_code"):
        recorder.sessions_completed += 1


async def probe_trivial(client: httpx.AsyncClient, recorder: Recorder, stop: asyncio.Event) -> None:
    while not stop.is_set():
        await recorder.call(client, "trivial", "GET", f"{API}/utils/health")
        await asyncio.sleep(0.1)


def percentiles_ms(values: list[float]) -> tuple[float, float]:
    array = np.asarray(values) * 1000
    return float(np.percentile(array, 50)), float(np.percentile(array, 99))
