"""Whether an admin login's time tells if the account exists (issue 9, finding 6).

Logs in ``--rounds`` times each, interleaved, with a wrong password for an existing
account and for an unknown name, through the whole app in this process (the test
client, a throw-away SQLite database; rate limits lifted for the run), and compares the
medians: the ratio should be close to 1 (before the fix: ~90×, Argon2 ran only for
existing accounts). The LAST stdout line is one JSON object.

    python benchmarks/login_timing.py [--rounds 40]
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from server.cli import _alembic_upgrade
from server.config import Settings
from server.db import make_engine
from server.main import create_app
from server.services.admins import create_admin


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rounds", type=int, default=40)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="robobarista-login-") as tmp:
        settings = Settings(
            environment="development",
            data_dir=Path(tmp),
            login_limits_per_address="100000/minute",
            login_limits_per_address_account="100000/minute",
            login_limits_per_account="100000/minute",
        )
        _alembic_upgrade(settings)
        engine = make_engine(settings.sqlalchemy_url)
        with Session(engine) as db:
            create_admin(db=db, username="alice", password="alices-password-1")
        engine.dispose()
        app = create_app(settings)
        times: dict[str, list[float]] = {"existing": [], "unknown": []}
        with TestClient(app) as client:
            for i in range(args.rounds + 2):
                for kind, name in (("existing", "alice"), ("unknown", f"nobody-{i}")):
                    start = time.perf_counter()
                    response = client.post(
                        "/api/v1/admin/login", json={"username": name, "password": "wrong-one"}
                    )
                    elapsed = time.perf_counter() - start
                    assert response.status_code == 401, response.text
                    if i >= 2:  # the first rounds warm up
                        times[kind].append(elapsed)
        app.state.engine.dispose()
    existing = statistics.median(times["existing"]) * 1000
    unknown = statistics.median(times["unknown"]) * 1000
    ratio = existing / unknown
    print(f"median login, wrong password: existing account {existing:.1f} ms, "
          f"unknown name {unknown:.1f} ms (ratio {ratio:.2f})")  # fmt: skip
    print(json.dumps({"rounds": args.rounds, "existing_ms": round(existing, 2),
                      "unknown_ms": round(unknown, 2), "ratio": round(ratio, 3)}))  # fmt: skip
    return 0 if 0.67 < ratio < 1.5 else 1


if __name__ == "__main__":
    raise SystemExit(main())
