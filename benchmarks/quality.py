"""The quality views from the database: per task the consensus and DTW-MT, per worker the
medians, for the default synthetic set's 1225 crowd demonstrations.

    python benchmarks/quality.py [--runs 5]

Imports the default synthetic dataset into a throw-away SQLite database, then times
through the real app (``TestClient``, the routes the dashboard calls):

- *cold*: ``GET /admin/quality/tasks`` then ``GET /admin/quality/workers`` with an empty
  cache (every task's DTW-MT computed: all its pairs, its expert, its seeds);
- *warm*: the same again (nothing changed: only the database read);
- *one new demonstration*: a worker submits a session, then the same (only the
  changed tasks are recomputed).

The first cold run also pays for the process's first queries (SQLAlchemy's statement
cache, SQLite's page cache); it is reported apart (``cold_s_first``). numba's compile (or
cache load) is excluded: one DTW-MT is computed first, and reported.
Baseline, same process, same database: reading every crowd demonstration with its
waypoints (``SELECT`` and JSON decode, nothing computed); each time is also given as a
ratio to it. Target: cold under 1 s. The last line of the output is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script from anywhere: import tests.*
    sys.path.insert(0, str(ROOT))

import sqlalchemy as sa  # noqa: E402
from fastapi.testclient import TestClient  # noqa: E402
from pydantic import SecretStr  # noqa: E402
from sqlalchemy.orm import Session  # noqa: E402

from robobarista_core.dtw import dtw_mt  # noqa: E402
from robobarista_core.synth import SynthConfig, generate  # noqa: E402
from server import models  # noqa: E402
from server.blobstore import BlobStore  # noqa: E402
from server.config import Settings  # noqa: E402
from server.main import create_app  # noqa: E402
from server.services.admins import ensure_first_admin  # noqa: E402
from server.services.datasets import import_dataset  # noqa: E402
from server.services.quality import QualityCache  # noqa: E402
from server.services.trajectories import trajectory_from_rows  # noqa: E402
from tests.server.helpers import demonstration_body, invite_entry  # noqa: E402

PASSWORD = "benchmark-password"


def _views(client: TestClient, headers: dict[str, str]) -> float:
    started = time.perf_counter()
    for path in ("/api/v1/admin/quality/tasks", "/api/v1/admin/quality/workers"):
        response = client.get(path, headers=headers)
        assert response.status_code == 200, response.text
    return time.perf_counter() - started


def _read_all(engine: sa.Engine) -> float:
    started = time.perf_counter()
    with Session(engine) as db:
        rows = db.execute(
            sa.select(models.CrowdDemonstration.id, models.CrowdDemonstration.waypoints)
        )
        count = sum(1 for _ in rows)
    assert count >= 1225
    return time.perf_counter() - started


def _submit_session(client: TestClient, settings: Settings, participant: str) -> int:
    entry = client.post("/api/v1/sessions", json=invite_entry(settings, participant)).json()
    headers = {"Authorization": f"Bearer {entry['token']}"}
    for k, a in enumerate(entry["session"]["assignments"]):
        body = demonstration_body(f"{participant}-{k:05d}")
        response = client.post(
            f"/api/v1/assignments/{a['id']}/demonstration", json=body, headers=headers
        )
        assert response.status_code == 201, response.text
    return len(entry["session"]["assignments"])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5, help="repetitions of each timing")
    args = parser.parse_args(argv)

    dataset = generate(SynthConfig())
    crowd = dataset.demonstrations("crowd")
    started = time.perf_counter()
    dtw_mt(crowd[0].trajectory, crowd[1].trajectory)
    compile_s = time.perf_counter() - started

    with tempfile.TemporaryDirectory(prefix="robobarista-quality-") as tmp:
        settings = Settings(
            data_dir=Path(tmp),
            first_admin_username="admin",
            first_admin_password=SecretStr(PASSWORD),
            rate_limit_per_minute=0,
        )
        app = create_app(settings)
        from server.cli import _alembic_upgrade

        _alembic_upgrade(settings)
        engine = app.state.engine
        with Session(engine) as db:
            import_dataset(db=db, blobs=BlobStore(settings.blob_path), dataset=dataset)
            db.commit()
            ensure_first_admin(db=db, settings=settings)
            tasks = db.scalar(sa.select(sa.func.count()).select_from(models.ManualStep))
        with TestClient(app) as client:
            token = client.post(
                "/api/v1/admin/login", json={"username": "admin", "password": PASSWORD}
            ).json()["access_token"]
            headers = {"Authorization": f"Bearer {token}"}
            baseline = statistics.median(_read_all(engine) for _ in range(args.runs))
            # the numbers are right: one task's consensus, recomputed by hand below
            detail = client.get("/api/v1/admin/quality/tasks", headers=headers).json()["data"][0]
            with Session(engine) as db:
                rows = db.scalars(
                    sa.select(models.CrowdDemonstration).where(
                        models.CrowdDemonstration.step_id == detail["step_id"],
                        models.CrowdDemonstration.review == "accepted",
                    )
                ).all()
                ok = any(r.id == detail["consensus_id"] for r in rows)
                trajectories = {r.id: trajectory_from_rows(r.waypoints) for r in rows}
                centre = trajectories[detail["consensus_id"]]
                others = [
                    dtw_mt(centre, t)
                    for i, t in trajectories.items()
                    if i != detail["consensus_id"]
                ]
                ok = ok and abs(statistics.median(others) - detail["median_dtw_mt"]) < 1e-9
            cold, warm, changed = [], [], []
            for run in range(args.runs):
                app.state.quality_cache = QualityCache()
                cold.append(_views(client, headers))
                warm.append(_views(client, headers))
                submitted = _submit_session(client, settings, f"bench-{run}")
                computed = app.state.quality_cache.computed
                changed.append(_views(client, headers))
                recomputed = app.state.quality_cache.computed - computed
        app.state.engine.dispose()

    demos = len(crowd)
    c, w, n = statistics.median(cold), statistics.median(warm), statistics.median(changed)
    print(
        f"{demos} crowd demonstrations, {tasks} tasks; "
        f"numba compile/cache load {compile_s:.2f} s (excluded)"
    )
    print(f"{'view (tasks + workers)':<34} {'median s':>9} {'max s':>7} {'× read':>7}")
    for name, values in (
        ("cold (every task computed)", cold),
        ("warm (cached)", warm),
        (f"after {submitted} new submissions", changed),
    ):
        m = statistics.median(values)
        print(f"{name:<34} {m:9.3f} {max(values):7.3f} {m / baseline:7.1f}")
    print(f"baseline: read every demonstration with its waypoints {baseline:.3f} s")
    print(f"tasks recomputed after the new submissions: {recomputed}; consensus checked: {ok}")
    print("target: cold under 1 s:", "met" if c < 1.0 else "NOT met")
    print(
        json.dumps(
            {
                "demonstrations": demos,
                "tasks": tasks,
                "cold_s": round(c, 3),
                "cold_s_max": round(max(cold), 3),
                "cold_s_first": round(cold[0], 3),
                "warm_s": round(w, 3),
                "after_new_submissions_s": round(n, 3),
                "tasks_recomputed": recomputed,
                "baseline_read_s": round(baseline, 3),
                "cold_ratio_to_read": round(c / baseline, 1),
                "compile_s": round(compile_s, 2),
                "consensus_checked": ok,
                "runs": args.runs,
            }
        )
    )
    return 0 if c < 1.0 and ok else 1


if __name__ == "__main__":
    sys.exit(main())
