"""Command line of the server: ``robobarista COMMAND`` (or ``python -m server.cli COMMAND``).

    db upgrade                  migrate the database to the newest schema
    db import DATASET_DIR       load a Robobarista-format dataset
    db export OUT_DIR [--include-rejected]
                                write the database back as a Robobarista-format dataset
    scene add FILE --object NAME [--segment] [--up auto|camera|z]
                                a scan (PLY, PCD, x,y,z[,r,g,b] text) as a new object's
                                scene, z up from its support plane; its supervoxels queued
                                for the worker, or computed now with --segment
    admin create [NAME] [--role owner|labeller] [--password-stdin]
                                a new admin account (password from a prompt or stdin;
                                without NAME: owner-<random>, printed)
    admin set-password NAME [--password-stdin]
                                change an admin's password
    admin list                  the admin accounts, one JSON object a line
    invite STUDY [--participant P] [--expires-in-days N]
                                print the code of an invite link for STUDY (personal
                                with --participant); it expires
    prolific-code STUDY_ID      the completion code to enter in a Prolific study
    openapi [OUT]               write the OpenAPI schema as JSON (stdout by default)
    serve [--demo] [--worker]   upgrade, create the first admin, (import the demo data,)
                                (start a worker beside it,) print the URL and run uvicorn
    worker [--name N] [--once]  claim and run background jobs (retraining...)
    api-key create NAME | list | revoke ID
                                robots' API keys for the prediction API

Settings come from ``ROBOBARISTA_*`` variables (see ``server/config.py``); the
defaults are a SQLite file and a blob folder under ``./data``.
"""

from __future__ import annotations

import argparse
import gc
import json
import logging
import signal
import socket
import subprocess
import sys
from collections.abc import Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any, get_args

from sqlalchemy import Engine
from sqlalchemy.orm import Session

from robobarista_core.errors import RobobaristaError
from server.config import Settings
from server.errors import InvalidInputError, ServiceError
from server.schemas import AdminRole


def _alembic_upgrade(settings: Settings) -> None:
    from alembic import command
    from alembic.config import Config

    root = Path(__file__).resolve().parents[1]
    config = Config(str(root / "alembic.ini"))
    config.set_main_option("script_location", str(root / "migrations"))
    config.attributes["settings"] = settings
    command.upgrade(config, "head")


def _session(settings: Settings) -> tuple[Engine, AbstractContextManager[Session]]:
    from server.db import make_engine, make_session_factory, session_scope

    engine = make_engine(settings.sqlalchemy_url)
    return engine, session_scope(make_session_factory(engine))


def cmd_db_import(settings: Settings, dataset_dir: Path) -> dict[str, int]:
    from robobarista_core.dataset.format import read_dataset
    from server.blobstore import BlobStore
    from server.services.datasets import import_dataset

    dataset = read_dataset(dataset_dir)
    _alembic_upgrade(settings)
    engine, scope = _session(settings)
    try:
        with scope as db:
            summary = import_dataset(db=db, blobs=BlobStore(settings.blob_path), dataset=dataset)
    finally:
        engine.dispose()
    return dict(summary.__dict__)


def cmd_db_export(
    settings: Settings, out_dir: Path, *, overwrite: bool, include_rejected: bool = False
) -> dict[str, object]:
    from robobarista_core.dataset.format import check_writable, write_dataset
    from server.blobstore import BlobStore
    from server.services import audit
    from server.services.datasets import export_dataset

    check_writable(out_dir, overwrite=overwrite)
    engine, scope = _session(settings)
    try:
        with scope as db:
            dataset = export_dataset(
                db=db, blobs=BlobStore(settings.blob_path), include_rejected=include_rejected
            )
            audit.record(
                db=db,
                admin=None,
                action="export.folder",
                target=str(out_dir),
                after={"include_rejected": include_rejected, "objects": len(dataset.objects)},
            )
    finally:
        engine.dispose()
    write_dataset(dataset, out_dir, overwrite=overwrite)
    return dataset.summary()


def cmd_scene_add(
    settings: Settings, path: Path, *, object_name: str, segment: bool, up: str = "auto"
) -> dict[str, object]:
    """Store a scan as a new object's scene (as the dashboard's upload does); with
    ``segment``, compute its supervoxels here (progress on stderr), else queue the job."""
    from server.blobstore import BlobStore
    from server.services import scenes

    if not path.is_file():
        raise FileNotFoundError(f"No such file: {path}")
    _alembic_upgrade(settings)
    engine, scope = _session(settings)
    blobs = BlobStore(settings.blob_path)
    try:
        with scope as db:
            obj = scenes.add_scene(
                db=db,
                blobs=blobs,
                settings=settings,
                data=path,
                filename=path.name,
                object_name=object_name,
                admin=None,
                segment=not segment,
                up=up,  # type: ignore[arg-type]
            )
            scene = obj.scene
            out: dict[str, object] = {
                "object_id": obj.id,
                "object": obj.name,
                "scene_id": scene.id,
                "points": scene.n_points,
                "dropped": scene.dropped_points,
                "format": scene.source_format,
                "plane": None if scene.plane is None else scene.plane["coefficients"],
                "segmentation_job": scene.segmentation_job_id,
            }
            if segment:

                def report(stage: str, fraction: float) -> None:
                    print(f"segmenting: {stage} {fraction:.0%}", file=sys.stderr)

                result = scenes.segment_scene(
                    db=db, blobs=blobs, scene_id=scene.id, progress=report
                )
                out["supervoxels"] = result["supervoxels"]
            return out
    finally:
        engine.dispose()


def _import_demo_if_empty(settings: Settings) -> bool:
    from sqlalchemy import func, select

    from robobarista_core.synth import SynthConfig, generate
    from server import models
    from server.blobstore import BlobStore
    from server.services.datasets import import_dataset

    engine, scope = _session(settings)
    try:
        with scope as db:
            if db.scalar(select(func.count()).select_from(models.Object)):
                return False
            print("importing the default synthetic dataset...", file=sys.stderr)
            dataset = generate(SynthConfig())
            import_dataset(db=db, blobs=BlobStore(settings.blob_path), dataset=dataset)
            return True
    finally:
        engine.dispose()


def _read_password(args: argparse.Namespace) -> str:
    """The new password: one line of stdin (``--password-stdin``), else asked twice."""
    if args.password_stdin:
        password = sys.stdin.readline().rstrip("\r\n")
    else:
        import getpass

        password = getpass.getpass("New password: ")
        if getpass.getpass("Repeat it: ") != password:
            raise ValueError("the two passwords differ")
    if not password:
        raise ValueError("no password given")
    return password


def cmd_admin(settings: Settings, args: argparse.Namespace) -> None:
    from server.services import admins

    _alembic_upgrade(settings)
    engine, scope = _session(settings)
    try:
        with scope as db:
            if args.admin_command == "list":
                for admin in admins.list_admins(db=db):
                    print(json.dumps({"username": admin.username, "role": admin.role,
                                      "active": admin.active}))  # fmt: skip
                return
            password = _read_password(args)
            if args.admin_command == "create":
                name = args.name if args.name is not None else admins.suggested_owner_name()
                admin = admins.create_admin(db=db, username=name, password=password, role=args.role)
                print(f"created {admin.role} {admin.username!r}")
                if admin.username.lower() in admins.GUESSABLE_NAMES:
                    print(
                        f"note: {admin.username!r} is a name attackers try first; a name of "
                        f"its own such as {admins.suggested_owner_name()!r} is harder to guess "
                        "(robobarista admin create without NAME makes one)",
                        file=sys.stderr,
                    )
            else:
                admin = admins.set_password(db=db, username=args.name, password=password)
                print(f"password of {admin.username!r} changed")
    finally:
        engine.dispose()


def cmd_openapi(out: Path | None) -> None:
    from server.main import create_app

    text = json.dumps(create_app(Settings()).openapi(), indent=2, sort_keys=True) + "\n"
    if out is None:
        sys.stdout.write(text)
    else:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)


@dataclass(frozen=True)
class LearningStart:
    """What the start lines say of the learning loop: the serving version (id, model),
    else the newest retrain job (id, status); a robot's API key made now."""

    serving: tuple[int, str] | None
    job: tuple[int, str] | None
    key: str | None


def _first_start_learning(settings: Settings) -> LearningStart:
    """On a demo start: a first retrain job when no model serves and none was ever
    enqueued, and a robot's API key when there is none."""
    from sqlalchemy import func, select

    from server import models
    from server.services import api_keys, registry, retraining

    engine, scope = _session(settings)
    try:
        with scope as db:
            serving = registry.serving_version(db=db)
            job = db.scalar(
                select(models.Job)
                .where(models.Job.kind == retraining.RETRAIN)
                .order_by(models.Job.id.desc())
            )
            if serving is None and job is None:
                job = retraining.enqueue_retrain(
                    db=db, settings=settings, trigger="first start"
                ).job
            key = None
            if not db.scalar(select(func.count()).select_from(models.ApiKey)):
                key = api_keys.create_api_key(db=db, name="demo-robot", admin=None)[1]
            return LearningStart(
                None if serving is None else (serving.id, serving.model_name),
                None if job is None else (job.id, job.status),
                key,
            )
    finally:
        engine.dispose()


def _start_worker() -> subprocess.Popen[bytes]:
    """``robobarista worker`` as a child process, with this process's environment (hence
    settings); its output goes where this process's goes."""
    return subprocess.Popen(
        [sys.executable, "-m", "server.cli", "worker", "--name", f"{socket.gethostname()}:serve"],
        cwd=Path(__file__).resolve().parents[1],
    )


def _run_uvicorn(app: Any, host: str, port: int, child: subprocess.Popen[bytes] | None) -> None:
    """uvicorn, passing its stop signal on to the worker beside it (uvicorn ends by
    raising the signal it caught again, so no ``finally`` of the caller runs then)."""
    import uvicorn

    class Server(uvicorn.Server):
        def handle_exit(self, sig: int, frame: FrameType | None) -> None:
            if child is not None and child.poll() is None:
                child.send_signal(signal.SIGTERM)  # it releases its job, then exits
            super().handle_exit(sig, frame)

    from server.connections import guarded_protocol

    # Proxy headers are the app's to judge (server.proxy: only the configured header,
    # only from the trusted proxies); uvicorn's would believe X-Forwarded-For from any
    # local client. The protocol bounds slow and many connections (server.connections);
    # the app serves no WebSockets.
    config = uvicorn.Config(
        app,
        host=host,
        port=port,
        log_level="info",
        proxy_headers=False,
        http=guarded_protocol(app.state.settings),
        ws="none",
    )
    Server(config).run()


def start_up(settings: Settings, *, host: str, port: int, demo: bool) -> list[str]:
    """What ``serve`` does before uvicorn starts: the secret key (made if missing), the
    migrations, the first admin, (the demo data); the lines to print."""
    from server.services.admins import ensure_first_admin
    from server.services.invites import issue_invite
    from server.services.retraining import recipe

    key_is_new = settings.secret_key is None and not settings.secret_key_path.exists()
    settings.signing_key()  # made now if missing, so that a bad key file stops the start
    _alembic_upgrade(settings)
    engine, scope = _session(settings)
    try:
        with scope as db:
            first = ensure_first_admin(db=db, settings=settings)
            admin_name = first.admin.username
    finally:
        engine.dispose()
    learning = LearningStart(None, None, None)
    if demo:
        _import_demo_if_empty(settings)
        learning = _first_start_learning(settings)
    invite = issue_invite(settings=settings, study="demo")
    base = f"http://{host}:{port}"
    docs = f"API docs {base}/docs" if settings.docs_served else "API docs off (production)"
    lines = [
        f"Robobarista at {base}{invite.link}",
        f"  the worker's entry link above (a plain invite; study 'demo'; expires "
        f"{invite.expires_at:%Y-%m-%d}); {docs}",
        f"Admin dashboard at {base}/admin/ (sign in as {admin_name!r})",
    ]
    if key_is_new:
        lines.append(
            f"  a new secret key signs tokens: kept in {settings.secret_key_path} (mode 0600)"
        )
    change = f"change it with: robobarista admin set-password {admin_name}"
    if first.new_password is not None:
        lines.append(f"  admin {admin_name!r} created with the password {first.new_password}")
        lines.append(f"  (shown only this once; {change})")
    elif first.created:
        lines.append(
            f"  admin {admin_name!r} created with ROBOBARISTA_FIRST_ADMIN_PASSWORD ({change})"
        )
    elif settings.first_admin_password is not None:
        lines.append(
            f"  admin {admin_name!r} exists: ROBOBARISTA_FIRST_ADMIN_PASSWORD applies only when "
            f"the account is created and was not used; {change}"
        )
    if not (settings.webapp_dir / "index.html").is_file():
        lines.append(f"  the editor is not built ({settings.webapp_dir}): run ./scripts/start")
    name, _ = recipe(settings, {})
    if learning.serving is not None:
        lines.append(
            f"  model: version {learning.serving[0]} ({learning.serving[1]}) serves predictions"
        )
    elif learning.job is not None:
        lines.append(
            f"  model: retrain job {learning.job[0]} ({learning.job[1]}) trains {name!r} "
            f"({settings.retrain_preset} configuration) on the crowd's demonstrations; "
            "/api/v1/predict answers 503 until it serves"
        )
    lines.append(
        f"  model status: {base}/api/v1/predict/status (admins: /api/v1/admin/models, "
        "/api/v1/admin/jobs)"
    )
    if learning.key is not None:
        lines.append(f"  robot API key 'demo-robot': {learning.key}")
        lines.append("  (shown only this once; more with: robobarista api-key create NAME)")
    return lines


def cmd_serve(settings: Settings, *, host: str, port: int, demo: bool, worker: bool) -> None:
    from server.main import create_app

    lines = start_up(settings, host=host, port=port, demo=demo)
    child = _start_worker() if worker else None
    for line in lines:
        print(line)
    if child is not None:
        print(f"  a worker runs beside the server (pid {child.pid}); its lines start 'worker'")
    else:
        print("  no worker runs here: start one with `robobarista worker` to run jobs")
    import torch

    # Predictions are small matrix products, one request a thread: torch's own threads
    # only make requests wait for each other (48 ms a query instead of 0.6 ms on the
    # 2-core machine when it is busy).
    torch.set_num_threads(1)
    log = logging.getLogger("robobarista")  # e.g. "model version 3 (ours) loaded in 0.1 s"
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("%(levelname)s:     %(message)s"))
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    app = create_app(settings)
    # What start-up made (imports, the app, caches) lives as long as the process: out of
    # the collector's way, so that full collections stay short under load.
    gc.collect()
    gc.freeze()
    try:
        _run_uvicorn(app, host, port, child)
    finally:
        if child is not None:
            child.terminate()
            try:
                child.wait(timeout=60)
            except subprocess.TimeoutExpired:
                child.kill()
                child.wait()


def cmd_worker(settings: Settings, *, name: str | None, once: bool) -> int:
    import numba
    import torch

    from server.worker import Worker

    torch.set_num_threads(settings.worker_threads)
    numba.set_num_threads(min(settings.worker_threads, numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]
    return Worker(settings, name).run(once=once)


def cmd_api_key(settings: Settings, args: argparse.Namespace) -> None:
    from server.services import api_keys

    _alembic_upgrade(settings)
    engine, scope = _session(settings)
    try:
        with scope as db:
            if args.api_key_command == "create":
                row, key = api_keys.create_api_key(db=db, name=args.name, admin=None)
                print(key)
                print(f"API key {row.id} ({row.name!r}): shown only this once", file=sys.stderr)
            elif args.api_key_command == "revoke":
                row = api_keys.revoke_api_key(db=db, key_id=args.id, admin=None)
                print(f"API key {row.id} ({row.name!r}) revoked")
            else:
                for row in api_keys.list_api_keys(db=db):
                    print(json.dumps({"id": row.id, "name": row.name, "prefix": row.prefix,
                                      "revoked": row.revoked_at is not None}))  # fmt: skip
    finally:
        engine.dispose()


def _handle(args: argparse.Namespace) -> int:
    """Run one server command; a domain or settings error prints and exits with 2."""
    try:
        settings = Settings()
        if args.command == "db" and args.db_command == "upgrade":
            _alembic_upgrade(settings)
        elif args.command == "db" and args.db_command == "import":
            print(json.dumps(cmd_db_import(settings, args.dataset_dir)))
        elif args.command == "db" and args.db_command == "export":
            exported = cmd_db_export(
                settings,
                args.out_dir,
                overwrite=args.overwrite,
                include_rejected=args.include_rejected,
            )
            print(json.dumps(exported))
        elif args.command == "scene":
            added = cmd_scene_add(
                settings, args.file, object_name=args.object, segment=args.segment, up=args.up
            )
            print(json.dumps(added))
        elif args.command == "admin":
            cmd_admin(settings, args)
        elif args.command == "invite":
            from server.services.invites import issue_invite

            issued = issue_invite(
                settings=settings,
                study=args.study,
                participant=args.participant,
                expires_in_days=args.expires_in_days,
            )
            kind = f"personal, for {issued.participant}" if issued.participant else "plain"
            print(issued.code)
            print(f"{kind}; expires {issued.expires_at:%Y-%m-%d %H:%M} UTC", file=sys.stderr)
        elif args.command == "prolific-code":
            from server.security import prolific_completion_code

            print(prolific_completion_code(settings=settings, study=args.study_id))
        elif args.command == "openapi":
            cmd_openapi(args.out)
        elif args.command == "serve":
            cmd_serve(settings, host=args.host, port=args.port, demo=args.demo, worker=args.worker)
        elif args.command == "worker":
            return cmd_worker(settings, name=args.name, once=args.once)
        elif args.command == "api-key":
            cmd_api_key(settings, args)
    except InvalidInputError as error:  # e.g. a bad scan file: the message names the problem
        problems = (
            f"{'.'.join(str(part) for part in e.loc if part != 'body')}: {e.msg}"
            for e in error.errors
        )
        print(f"robobarista: error: {'; '.join(problems)}", file=sys.stderr)
        return 2
    except (RobobaristaError, ValueError, OSError) as error:
        print(f"robobarista: error: {error}", file=sys.stderr)
        return 2
    except ServiceError as error:  # e.g. objects already imported
        print(f"robobarista: error: {error.message}", file=sys.stderr)
        return 2
    return 0


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the server's commands to a sub-parser set.

    The ``robobarista`` command (``robobarista_core.cli``) finds this through the
    ``robobarista.commands`` entry point, so ``robobarista serve`` works while the
    core never imports the server.
    """
    db = sub.add_parser("db", help="database commands: upgrade, import, export")
    db.set_defaults(handler=_handle)
    db_sub = db.add_subparsers(dest="db_command", required=True, metavar="DB_COMMAND")
    db_sub.add_parser("upgrade", help="migrate the database to the newest schema")
    imp = db_sub.add_parser("import", help="load a Robobarista-format dataset")
    imp.add_argument("dataset_dir", type=Path)
    exp = db_sub.add_parser("export", help="write the database as a Robobarista-format dataset")
    exp.add_argument("out_dir", type=Path)
    exp.add_argument("--overwrite", action="store_true")
    exp.add_argument(
        "--include-rejected", action="store_true", help="keep rejected crowd demonstrations"
    )
    scene = sub.add_parser("scene", help="scenes: add a scan of a new appliance")
    scene.set_defaults(handler=_handle)
    scene_sub = scene.add_subparsers(dest="scene_command", required=True, metavar="SCENE_COMMAND")
    add = scene_sub.add_parser("add", help="a scan as a new object's scene")
    add.add_argument("file", type=Path, help="PLY, PCD or x,y,z[,r,g,b] text")
    add.add_argument("--object", required=True, help="the new object's name (e.g. obj200)")
    add.add_argument(
        "--segment", action="store_true", help="compute the supervoxels now, not in the worker"
    )
    add.add_argument(
        "--up",
        choices=("auto", "camera", "z"),
        default="auto",
        help="camera: one depth frame (y down); z: a scan about z up; auto: camera for an "
        "organized PCD, else the largest plane",
    )
    admin = sub.add_parser("admin", help="admin accounts: create, set-password, list")
    admin.set_defaults(handler=_handle)
    admin_sub = admin.add_subparsers(dest="admin_command", required=True, metavar="ADMIN_COMMAND")
    create = admin_sub.add_parser("create", help="a new admin account")
    create.add_argument(
        "name", nargs="?", help="default: owner- and 6 random characters (hard to guess)"
    )
    create.add_argument("--role", choices=get_args(AdminRole), default="owner")
    set_password = admin_sub.add_parser("set-password", help="change an admin's password")
    set_password.add_argument("name")
    for command in (create, set_password):
        command.add_argument(
            "--password-stdin", action="store_true", help="read the password from stdin"
        )
    admin_sub.add_parser("list", help="the admin accounts")
    invite = sub.add_parser("invite", help="print the code of an invite link (it expires)")
    invite.add_argument("study")
    invite.add_argument("--participant", help="a personal invite: the code names this participant")
    invite.add_argument(
        "--expires-in-days", type=float, help="default: ROBOBARISTA_INVITE_EXPIRY_DAYS (30)"
    )
    invite.set_defaults(handler=_handle)
    prolific = sub.add_parser(
        "prolific-code", help="the completion code to enter in a Prolific study"
    )
    prolific.add_argument("study_id")
    prolific.set_defaults(handler=_handle)
    openapi = sub.add_parser("openapi", help="write the OpenAPI schema as JSON")
    openapi.add_argument("out", type=Path, nargs="?", help="file to write (default: stdout)")
    openapi.set_defaults(handler=_handle)
    serve = sub.add_parser("serve", help="run the platform under uvicorn")
    serve.add_argument("--host", default="127.0.0.1")
    serve.add_argument("--port", type=int, default=8000)
    serve.add_argument(
        "--demo",
        action="store_true",
        help="import the synthetic set if empty; a first retrain job and a robot's API key",
    )
    serve.add_argument(
        "--worker", action="store_true", help="run a background worker beside the server"
    )
    serve.set_defaults(handler=_handle)
    worker = sub.add_parser("worker", help="claim and run background jobs (retraining...)")
    worker.add_argument("--name", help="this worker's name in the jobs (default: host:pid)")
    worker.add_argument("--once", action="store_true", help="run the jobs waiting now, then exit")
    worker.set_defaults(handler=_handle)
    api_key = sub.add_parser("api-key", help="robots' API keys: create, list, revoke")
    api_key.set_defaults(handler=_handle)
    key_sub = api_key.add_subparsers(dest="api_key_command", required=True, metavar="COMMAND")
    key_create = key_sub.add_parser("create", help="a new key (printed once)")
    key_create.add_argument("name")
    key_sub.add_parser("list", help="the keys (their first characters), one JSON a line")
    key_revoke = key_sub.add_parser("revoke", help="revoke a key by its id")
    key_revoke.add_argument("id", type=int)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="robobarista-server", description=__doc__.split("\n")[0])
    register(parser.add_subparsers(dest="command", required=True, metavar="COMMAND"))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return _handle(args)


if __name__ == "__main__":
    sys.exit(main())
