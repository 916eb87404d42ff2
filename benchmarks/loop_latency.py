"""How long new crowd work takes to reach robots, with nobody calling the admin API.

Starts the real platform as ``./scripts/start`` does (``robobarista serve --demo``: the
default synthetic dataset, uvicorn on 127.0.0.1, the quick preset) with one ``robobarista
worker`` beside it, and waits for the first model, which the worker trains on its own.
Then crowd workers go through their sessions (tutorial + tasks, each task's seeded
trajectory lowered by 1 cm at its contact waypoints — an edit that a reviewer accepts)
until ``RETRAIN_EVERY`` new demonstrations are in; the retrain starts by itself, the
guard decides, and a robot asks ``/predict`` until the new version answers.

Reported: the time from the last submission to the new version serving, split into the
wait for a worker, the training, the guard's evaluation and the swap (from the job's
rows). The LAST line is one JSON object. Goal: under 10 minutes on the 2-core machine.

    python benchmarks/loop_latency.py [--retrain-every 20] [--timeout-s 1800]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import uuid
from typing import Any

import httpx2 as httpx

from server.harness import LocalPlatform

API = "/api/v1"


def _lowered(waypoints: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The seed with its non-open waypoints 1 cm lower (a small, plausible edit)."""
    return [
        {**w, "translation": [w["translation"][0], w["translation"][1], w["translation"][2] - 0.01]}
        if w["gripper"] != "open"
        else w
        for w in waypoints
    ]


def _session(platform: LocalPlatform, wanted: int) -> int:
    """One crowd worker's session: the tutorial, then up to ``wanted`` tasks; how many."""
    with httpx.Client(base_url=platform.base_url + API, timeout=60) as crowd:
        entry = crowd.post(
            "/sessions",
            params={"bearer": "true"},
            json={"marketplace": "invite", "invite": platform.invite("demo")},
        )
        entry.raise_for_status()
        crowd.headers["Authorization"] = f"Bearer {entry.json()['token']}"
        tutorial, *tasks = entry.json()["session"]["assignments"]
        done = 0
        for k, assignment in enumerate([tutorial, *tasks[:wanted]]):
            payload = crowd.get(f"/assignments/{assignment['id']}").json()
            body = {
                "idempotency_key": uuid.uuid4().hex,
                "waypoints": _lowered(payload["seed"]["waypoints"]),
                "stats": {"duration_s": 40.0, "edit_count": 3},
            }
            response = crowd.post(f"/assignments/{assignment['id']}/demonstration", json=body)
            response.raise_for_status()
            done += k > 0
    return done


def _status(platform: LocalPlatform) -> dict[str, Any]:
    return dict(httpx.get(f"{platform.base_url}{API}/predict/status", timeout=30).json())


def _wait(probe: Any, timeout: float, what: str) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = probe()
        if value:
            return value
        time.sleep(0.5)
    raise SystemExit(f"timed out waiting for {what}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--retrain-every", type=int, default=20)
    parser.add_argument("--timeout-s", type=float, default=1800)
    args = parser.parse_args()
    settings = {
        "ROBOBARISTA_RETRAIN_PRESET": "quick",
        "ROBOBARISTA_RETRAIN_EVERY": str(args.retrain_every),
        "ROBOBARISTA_RATE_LIMIT_PER_MINUTE": "0",
        "ROBOBARISTA_PREDICT_LIMITS_PER_KEY": "",
    }
    started = time.monotonic()
    with LocalPlatform(
        demo=True, settings=settings, workers=("w1",), startup_timeout_s=900
    ) as platform:
        _wait(lambda: _status(platform).get("version") == 1, args.timeout_s, "a first model")
        first_s = time.monotonic() - started
        print(f"first model serving after {first_s:.0f} s", file=sys.stderr)
        key = platform.run("api-key", "create", "bench-arm")
        submitted = 0
        while submitted < args.retrain_every:
            submitted += _session(platform, min(10, args.retrain_every - submitted))
        last = time.monotonic()
        print(f"{submitted} demonstrations submitted; waiting for version 2", file=sys.stderr)
        body = {
            "points": [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.01, 0.0]],
            "instruction": "push",
        }

        def new_version() -> bool:
            answer = httpx.post(
                f"{platform.base_url}{API}/predict", json=body, headers={"X-API-Key": key}
            )
            return answer.status_code == 200 and answer.json()["model_version"] == 2

        _wait(lambda: new_version() or _refused(platform), args.timeout_s, "version 2 to serve")
        serving_s = time.monotonic() - last
        promoted = new_version()
        rows = platform.query(
            "SELECT created_at, claimed_at, finished_at, result FROM jobs "
            "WHERE kind = 'retrain' ORDER BY id DESC LIMIT 1"
        )
    created, claimed, finished, result = rows[0]
    result = json.loads(result) if isinstance(result, str) else result
    figures = {
        "submitted": submitted,
        "promoted": promoted,
        "reason": (result or {}).get("reason"),
        "first_model_s": round(first_s, 1),
        "last_submission_to_serving_s": round(serving_s, 1),
        "job_wait_s": _seconds(created, claimed),
        "job_run_s": _seconds(claimed, finished),
    }
    print(json.dumps(figures))


def _refused(platform: LocalPlatform) -> bool:
    """The newest retrain job finished without a promotion (then there is no v2 to wait for)."""
    rows = platform.query(
        "SELECT status, result FROM jobs WHERE kind = 'retrain' ORDER BY id DESC LIMIT 1"
    )
    if not rows or rows[0][0] not in ("succeeded", "failed"):
        return False
    result = json.loads(rows[0][1]) if isinstance(rows[0][1], str) else rows[0][1]
    return rows[0][0] == "failed" or not (result or {}).get("promoted")


def _seconds(a: Any, b: Any) -> float | None:
    from datetime import datetime

    if a is None or b is None:
        return None

    def parse(value: Any) -> datetime:
        return datetime.fromisoformat(value) if isinstance(value, str) else value

    return round((parse(b) - parse(a)).total_seconds(), 1)


if __name__ == "__main__":
    main()
