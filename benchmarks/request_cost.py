"""Server CPU per request of a crowd submission and of a robot's prediction, in process.

The two requests of the load benchmarks whose latency targets are not met
(``api_load.py``: ``POST /assignments/{id}/demonstration``; ``predict_load.py``:
``POST /predict`` with a 3000-point world-frame cloud), each sent ``--requests``
times straight to the ASGI app (no socket, no HTTP client: a minimal ASGI caller,
so the CPU measured is the app's: middleware, validation, the service function, the
database, the response), timed by the process's CPU clock (``time.process_time``:
unlike wall time, hardly moved by what else the machine runs).

The platform is built in a throw-away folder as ``serve`` builds it: migrations, a
synthetic dataset (``--objects``), SQLite (or ``--database-url``), the default
settings (rate limits on; ``--rate-limit-storage`` as the server's setting), each
worker entering by a plain invite from its own address behind the trusted proxy
header (as in ``api_load.py``), each robot its own API key; the served model is
similarity + weights, quick (the model's own time is not what is measured here: the
load benchmark gives it, about 2 ms for ``ours``).

``--base REV`` measures the same in a copy of revision REV (``git archive``) too, in
child processes alternated with this tree's (``--rounds`` each, the lowest per-request
figure of each kept), and reports the ratio after / before: the ratio of two CPU
figures of the same machine taken minutes apart. ``--profile`` prints the top
functions by cumulative time (cProfile) of each kind of request instead.

The table goes to stdout; the LAST line is one JSON object (``submit_cpu_ms``,
``predict_cpu_ms``, with ``--base`` also ``base_submit_cpu_ms``, ``base_predict_cpu_ms``,
``submit_ratio``, ``predict_ratio``).

    python benchmarks/request_cost.py [--requests 300] [--base main] [--rounds 3]
                                      [--profile] [--database-url URL]
"""

from __future__ import annotations

import argparse
import asyncio
import cProfile
import io
import json
import pstats
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
API = "/api/v1"
POINTS = 3000
FORWARDED_HEADER = "X-Forwarded-For"  # server.harness's (not imported: a base copy may lack it)


# -- a minimal ASGI client: the app's CPU only ----------------------------------------------
async def asgi_call(
    app: Any, method: str, path: str, headers: dict[str, str], body: bytes = b""
) -> tuple[int, bytes]:
    """One HTTP request to ``app`` as uvicorn would hand it over from 127.0.0.1."""
    raw = [(k.lower().encode(), v.encode()) for k, v in headers.items()]
    if body:
        raw.append((b"content-length", str(len(body)).encode()))
    path, _, query = path.partition("?")
    scope = {
        "type": "http",
        "asgi": {"version": "3.0", "spec_version": "2.3"},
        "http_version": "1.1",
        "method": method,
        "scheme": "http",
        "path": path,
        "raw_path": path.encode(),
        "query_string": query.encode(),
        "root_path": "",
        "headers": raw,
        "client": ("127.0.0.1", 50000),
        "server": ("127.0.0.1", 8000),
        "state": {},
    }
    sent = False

    async def receive() -> dict[str, Any]:
        nonlocal sent
        if sent:
            await asyncio.sleep(3600)  # no disconnect while the app works
        sent = True
        return {"type": "http.request", "body": body, "more_body": False}

    status = 0
    chunks: list[bytes] = []

    async def send(message: dict[str, Any]) -> None:
        nonlocal status
        if message["type"] == "http.response.start":
            status = message["status"]
        elif message["type"] == "http.response.body":
            chunks.append(message.get("body", b""))

    await app(scope, receive, send)
    return status, b"".join(chunks)


def _address(index: int) -> str:
    return f"198.18.{index // 250}.{index % 250 + 1}"


# -- the platform ------------------------------------------------------------------------------
class Platform:
    """The app on a fresh database holding the synthetic set, a serving model, API keys."""

    def __init__(self, folder: Path, args: argparse.Namespace) -> None:
        from alembic import command
        from alembic.config import Config
        from sqlalchemy.orm import Session

        from robobarista_core.learning import create, model_class
        from robobarista_core.synth import SynthConfig, generate
        from server.blobstore import BlobStore
        from server.config import Settings
        from server.db import make_engine
        from server.main import create_app
        from server.services import api_keys, registry
        from server.services.datasets import import_dataset
        from server.services.training_data import current_training_set

        values: dict[str, Any] = {
            "environment": "test",
            "secret_key": "request-cost-secret-0123456789abcdef",
            "data_dir": folder,
            "database_url": args.database_url or f"sqlite:///{folder / 'robobarista.sqlite3'}",
            "forwarded_header": FORWARDED_HEADER,
            "target_demonstrations_per_task": 1000,
        }
        if args.rate_limit_storage:
            values["rate_limit_storage"] = args.rate_limit_storage
        self.settings = settings = Settings(**values)
        config = Config(str(ROOT / "alembic.ini"))
        config.set_main_option("script_location", str(ROOT / "migrations"))
        config.attributes["settings"] = settings
        command.upgrade(config, "head")
        self.dataset = generate(SynthConfig(objects=args.objects, seed=1))
        engine = make_engine(settings.sqlalchemy_url)
        blobs = BlobStore(settings.blob_path)
        with Session(engine, expire_on_commit=False) as db:
            import_dataset(db=db, blobs=blobs, dataset=self.dataset)
            db.commit()
            training = current_training_set(db=db, blobs=blobs, model_name=args.model)
            quick = model_class(args.model).config_class.quick()
            model = create(args.model, quick).fit(training.dataset)
            version = registry.add_candidate(
                db=db,
                blobs=blobs,
                model=model,
                training={**training.record, "model": args.model},
                job_id=None,
                parent_id=None,
            )
            registry.promote(db=db, version_id=version.id)
            self.keys = [
                api_keys.create_api_key(db=db, name=f"robot-{k}", admin=None)[1]
                for k in range(args.robots)
            ]
        engine.dispose()
        self.app = create_app(settings)
        self.app.state.serving.refresh()  # what the lifespan's poller does first
        self.workers = 0

    def call(self, method: str, path: str, headers: dict[str, str], body: Any = None) -> Any:
        data = b"" if body is None else json.dumps(body).encode()
        extra = {"content-type": "application/json"} if body is not None else {}
        status, out = asyncio.run(asgi_call(self.app, method, path, {**headers, **extra}, data))
        if status >= 400:
            raise RuntimeError(f"{method} {path}: {status} {out[:300]!r}")
        return json.loads(out) if out else None

    def submissions(self, count: int) -> list[tuple[str, dict[str, str], bytes]]:
        """``count`` submissions (path, headers, body) of open assignments, in an order
        the server accepts (each session's tutorial first), from new workers."""
        from server.security import make_invite

        out: list[tuple[str, dict[str, str], bytes]] = []
        while len(out) < count:
            address = {FORWARDED_HEADER: _address(self.workers)}
            self.workers += 1
            invite = make_invite(settings=self.settings, study="cost")
            entry = self.call(
                "POST",
                f"{API}/sessions?bearer=true",
                address,
                {"marketplace": "invite", "invite": invite},
            )
            headers = {"authorization": f"Bearer {entry['token']}", **address}
            for summary in entry["session"]["assignments"]:
                payload = self.call("GET", f"{API}/assignments/{summary['id']}", headers)
                waypoints = payload["seed"]["waypoints"]
                for w in waypoints[1:]:  # a small edit, as api_load.py makes
                    w["translation"] = [x + 0.002 for x in w["translation"]]
                body = {
                    "idempotency_key": uuid.uuid4().hex,
                    "waypoints": waypoints,
                    "stats": {"duration_s": 15.0, "edit_count": 3},
                }
                path = f"{API}/assignments/{summary['id']}/demonstration"
                out.append((path, headers, json.dumps(body).encode()))
        return out[:count]

    def predictions(self, count: int) -> list[tuple[str, dict[str, str], bytes]]:
        """``count`` predict requests as predict_load.py sends them: a part's 3000
        points placed in the world at a random pose, its instruction, robots in turn."""
        from robobarista_core.rotations import from_axis_angle, to_matrix

        rng = np.random.default_rng(0)
        tasks = self.dataset.tasks()
        bodies = []
        for k in range(len(self.keys)):
            task = tasks[(k * 7) % len(tasks)]
            xyz = task.part.points.xyz
            pick = rng.choice(len(xyz), POINTS, replace=len(xyz) < POINTS)
            spin = to_matrix(from_axis_angle([0.0, 0.0, 1.0], rng.uniform(-np.pi, np.pi)))
            world = xyz[pick] @ np.asarray(spin).T + rng.uniform([-0.5, 0.5, 0.6], [0.5, 1.5, 1.2])
            world += rng.normal(scale=0.0005, size=world.shape)
            body = {
                "points": np.round(world, 5).tolist(),
                "instruction": task.instruction,
                "frame": "world",
            }
            bodies.append(json.dumps(body).encode())
        return [
            (
                f"{API}/predict",
                {"x-api-key": self.keys[k % len(self.keys)], "content-type": "application/json"},
                bodies[k % len(bodies)],
            )
            for k in range(count)
        ]


def run_requests(app: Any, requests: Sequence[tuple[str, dict[str, str], bytes]]) -> float:
    """CPU seconds per request to answer ``requests`` (POSTs) one after the other."""

    async def go() -> float:
        start = time.process_time()
        for path, headers, body in requests:
            status, out = await asgi_call(
                app, "POST", path, {"content-type": "application/json", **headers}, body
            )
            if status >= 400:
                raise RuntimeError(f"POST {path}: {status} {out[:300]!r}")
        return (time.process_time() - start) / len(requests)

    return asyncio.run(go())


def profiled(
    app: Any, requests: Sequence[tuple[str, dict[str, str], bytes]], top: int, dump: Path | None
) -> str:
    """cProfile's top functions over ``requests``, by the CPU clock. cProfile sees one
    thread: the app's worker-thread calls (sync routes and dependencies) run inline,
    on the event loop's thread, meanwhile."""
    import anyio.to_thread

    threaded = anyio.to_thread.run_sync

    async def inline(func: Callable[..., Any], *args: Any, **_: Any) -> Any:
        return func(*args)

    profile = cProfile.Profile(time.thread_time)  # CPU: inflates call-heavy code
    anyio.to_thread.run_sync = inline  # type: ignore[assignment]
    try:
        profile.enable()
        run_requests(app, requests)
        profile.disable()
    finally:
        anyio.to_thread.run_sync = threaded
    if dump is not None:
        profile.dump_stats(dump)
    out = io.StringIO()
    stats = pstats.Stats(profile, stream=out).strip_dirs().sort_stats("cumulative")
    stats.print_stats(top)
    out.write("\n-- by own time --\n")
    stats.sort_stats("tottime").print_stats(top)
    return out.getvalue()


def measure(args: argparse.Namespace) -> dict[str, float]:
    """This tree's CPU ms per submit and per prediction (after a warm-up of each)."""
    with tempfile.TemporaryDirectory(prefix="request-cost-") as folder:
        platform = Platform(Path(folder), args)
        warm, n = 20, args.requests
        # each submission once (a second time it would be a retry: answered from storage)
        submits = platform.submissions(warm + n * (2 if args.profile else 1))
        predicts = platform.predictions(warm + n)
        run_requests(platform.app, submits[:warm])
        run_requests(platform.app, predicts[:warm])
        if args.profile:
            for name, requests in (("submit", submits[-n:]), ("predict", predicts[warm:])):
                print(f"==== {name}: {len(requests)} requests ====")
                dump = (
                    None if args.profile_dump is None else Path(f"{args.profile_dump}{name}.prof")
                )
                print(profiled(platform.app, requests, args.top, dump))
        submit = run_requests(platform.app, submits[warm : warm + n])
        predict = run_requests(platform.app, predicts[warm:])
        platform.app.state.engine.dispose()
    return {"submit_cpu_ms": 1000 * submit, "predict_cpu_ms": 1000 * predict}


def _child(tree: Path, args: argparse.Namespace) -> dict[str, float]:
    """``measure`` in a child process running the code of ``tree``."""
    command = [sys.executable, str(ROOT / "benchmarks" / "request_cost.py"), "--child"]
    command += ["--requests", str(args.requests), "--objects", str(args.objects)]
    command += ["--robots", str(args.robots), "--model", args.model]
    if args.database_url:
        command += ["--database-url", args.database_url]
    if args.rate_limit_storage:
        command += ["--rate-limit-storage", args.rate_limit_storage]
    env_path = f"{tree}"
    done = subprocess.run(
        command,
        cwd=tree,
        env={**_environ(), "PYTHONPATH": env_path, "ROBOBARISTA_REQUEST_COST_ROOT": str(tree)},
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        raise RuntimeError(f"measuring {tree} failed:\n{done.stderr[-3000:]}")
    result: dict[str, float] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


def _environ() -> dict[str, str]:
    import os

    return {k: v for k, v in os.environ.items() if not k.startswith("ROBOBARISTA_")}


def _export(rev: str, folder: Path) -> Path:
    """The tree of ``rev`` (git archive) in ``folder``, with this script copied in."""
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", "--format=tar", rev],
        capture_output=True,
        check=True,
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    (folder / "benchmarks").mkdir(exist_ok=True)
    (folder / "benchmarks" / "request_cost.py").write_text(Path(__file__).read_text())
    return folder


def compare(args: argparse.Namespace, progress: Callable[[str], None]) -> dict[str, float]:
    with tempfile.TemporaryDirectory(prefix="request-cost-base-") as folder:
        base = _export(args.base, Path(folder))
        runs: dict[str, list[dict[str, float]]] = {"base": [], "head": []}
        for k in range(args.rounds):
            for name, tree in (("base", base), ("head", ROOT)):
                runs[name].append(_child(tree, args))
                progress(f"round {k + 1}/{args.rounds} {name}: {runs[name][-1]}")
    out: dict[str, float] = {}
    for kind in ("submit", "predict"):
        before = min(r[f"{kind}_cpu_ms"] for r in runs["base"])
        after = min(r[f"{kind}_cpu_ms"] for r in runs["head"])
        out[f"base_{kind}_cpu_ms"] = round(before, 3)
        out[f"{kind}_cpu_ms"] = round(after, 3)
        out[f"{kind}_ratio"] = round(after / before, 3)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--requests", type=int, default=300, help="requests of each kind")
    parser.add_argument("--objects", type=int, default=8, help="objects of the synthetic set")
    parser.add_argument("--model", default="ours", help="the served model (quick config)")
    parser.add_argument("--robots", type=int, default=50, help="API keys (robots) in turn")
    parser.add_argument("--database-url", help="default: SQLite in a throw-away folder")
    parser.add_argument("--rate-limit-storage", help="the setting (default: auto)")
    parser.add_argument("--base", help="a git revision to compare with (e.g. main)")
    parser.add_argument("--rounds", type=int, default=3, help="with --base: runs of each tree")
    parser.add_argument("--profile", action="store_true", help="print cProfile's top functions")
    parser.add_argument("--top", type=int, default=40, help="functions --profile prints")
    parser.add_argument(
        "--profile-dump", help="with --profile: save the stats to PREFIX{submit,predict}.prof"
    )
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.base and args.database_url:
        parser.error("--base runs on SQLite (each child its own database)")
    if args.base:
        result = compare(args, lambda line: print(line, file=sys.stderr))
        print(f"{'request':10} {'before ms':>10} {'after ms':>10} {'ratio':>7}")
        for kind in ("submit", "predict"):
            print(
                f"{kind:10} {result[f'base_{kind}_cpu_ms']:10.2f} "
                f"{result[f'{kind}_cpu_ms']:10.2f} {result[f'{kind}_ratio']:7.3f}"
            )
    else:
        result = {k: round(v, 3) for k, v in measure(args).items()}
        if not args.child:
            print(f"submit  {result['submit_cpu_ms']:.2f} ms CPU a request")
            print(f"predict {result['predict_cpu_ms']:.2f} ms CPU a request")
    print(json.dumps({"requests": args.requests, **result}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
