"""``create_app(settings)``: the FastAPI application."""

from __future__ import annotations

import asyncio
import time
from collections import defaultdict, deque
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.middleware.gzip import GZipMiddleware
from fastapi.responses import HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from sqlalchemy.exc import DataError
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from server.api.main import api_router
from server.blobstore import BlobNotFoundError, BlobStore
from server.config import Settings, get_settings
from server.db import make_engine, make_session_factory
from server.errors import InvalidInputError, ServiceError
from server.services.predictions import ServingModel

API_PREFIX = "/api/v1"


class BodyLimit:
    """Refuse request bodies over ``limit`` bytes with 413, before they are read whole."""

    def __init__(self, app: ASGIApp, limit: int) -> None:
        self.app = app
        self.limit = limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = dict(scope.get("headers", [])).get(b"content-length")
        if declared is not None and (not declared.isdigit() or int(declared) > self.limit):
            await _too_large(self.limit)(scope, receive, send)
            return
        seen = 0

        async def limited() -> Message:
            nonlocal seen
            message = await receive()
            seen += len(message.get("body", b""))
            if seen > self.limit:
                raise _BodyTooLargeError
            return message

        try:
            await self.app(scope, limited, send)
        except _BodyTooLargeError:
            await _too_large(self.limit)(scope, receive, send)


class ConcurrencyLimit:
    """At most ``limit`` requests inside the app at once; the others wait their turn.

    A request holds a pooled database connection from its first query until its
    session closes, and runs its handlers on uvicorn's 40 worker threads. With more
    requests inside than threads or connections, each side can wait for the other
    (connections held by requests waiting for a thread, threads waiting for a
    connection). Keeping ``limit`` below both makes that impossible; the queue is on
    the event loop, where waiting costs nothing.
    """

    def __init__(self, app: ASGIApp, limit: int) -> None:
        self.app = app
        self.slots = asyncio.Semaphore(limit)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        async with self.slots:
            await self.app(scope, receive, send)


class RateLimit:
    """At most ``per_minute`` requests per caller in any sliding minute, else 429.

    The caller is the bearer token when there is one (workers behind one address
    stay apart), else the client address. In-process: one limiter per app process.
    """

    def __init__(self, app: ASGIApp, per_minute: int) -> None:
        self.app = app
        self.per_minute = per_minute
        self.window = 60.0
        self.calls: dict[bytes, deque[float]] = defaultdict(deque)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or self.per_minute == 0:
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers", []))
        client = scope.get("client") or ("?", 0)
        key = headers.get(b"authorization") or str(client[0]).encode()
        now = time.monotonic()
        calls = self.calls[key]
        while calls and calls[0] <= now - self.window:
            calls.popleft()
        if len(calls) >= self.per_minute:
            retry = max(1, int(calls[0] + self.window - now) + 1)
            response = JSONResponse(
                {"detail": f"too many requests: at most {self.per_minute} a minute"},
                status_code=429,
                headers={"Retry-After": str(retry)},
            )
            await response(scope, receive, send)
            return
        calls.append(now)
        if len(self.calls) > 100_000:  # forget idle callers
            for stale in [k for k, v in self.calls.items() if not v or v[-1] <= now - self.window]:
                del self.calls[stale]
        await self.app(scope, receive, send)


class _BodyTooLargeError(Exception):
    pass


def _too_large(limit: int) -> JSONResponse:
    return JSONResponse({"detail": f"request body over {limit} bytes"}, status_code=413)


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    """The serving model's poller runs while the app serves (see services/predictions)."""
    app.state.serving.start()
    try:
        yield
    finally:
        app.state.serving.stop()


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or get_settings()
    app = FastAPI(
        title="Robobarista",
        summary="Crowd-sourced manipulation demonstrations for household object parts",
        openapi_url=f"{API_PREFIX}/openapi.json",
        docs_url="/docs",
        lifespan=_lifespan,
    )
    engine = make_engine(
        settings.sqlalchemy_url,
        pool_size=settings.db_pool_size,
        max_overflow=settings.db_max_overflow,
    )
    app.state.settings = settings
    app.state.engine = engine
    app.state.session_factory = make_session_factory(engine)
    app.state.blobs = BlobStore(settings.blob_path)
    app.state.serving = ServingModel(
        sessions=app.state.session_factory, blobs=app.state.blobs, poll_s=settings.model_poll_s
    )

    @app.exception_handler(InvalidInputError)
    async def _invalid(_request: Request, error: InvalidInputError) -> JSONResponse:
        detail = [{"loc": list(e.loc), "msg": e.msg, "type": "value_error"} for e in error.errors]
        return JSONResponse({"detail": jsonable_encoder(detail)}, status_code=422)

    @app.exception_handler(RequestValidationError)
    async def _schema(_request: Request, error: RequestValidationError) -> JSONResponse:
        # Only loc, msg and type: the offending input may be NaN, which JSON cannot carry.
        detail = [
            {"loc": list(e.get("loc", ())), "msg": str(e.get("msg", "")), "type": e.get("type")}
            for e in error.errors()
        ]
        return JSONResponse({"detail": jsonable_encoder(detail)}, status_code=422)

    @app.exception_handler(ServiceError)
    async def _service(_request: Request, error: ServiceError) -> JSONResponse:
        return JSONResponse({"detail": error.message}, status_code=error.status_code)

    @app.exception_handler(DataError)
    async def _data(_request: Request, error: DataError) -> JSONResponse:
        # The database refused a value that validation let through (a safety net).
        reason = str(error.orig).splitlines()[0] if error.orig else "invalid value"
        return JSONResponse({"detail": f"a value cannot be stored: {reason}"}, status_code=422)

    @app.exception_handler(BlobNotFoundError)
    async def _blob(_request: Request, error: BlobNotFoundError) -> JSONResponse:
        return JSONResponse({"detail": f"stored data missing: {error}"}, status_code=404)

    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["*"],
            allow_headers=["*"],
        )
    app.add_middleware(ConcurrencyLimit, limit=settings.max_concurrent_requests)
    app.add_middleware(BodyLimit, limit=settings.max_request_bytes)
    app.add_middleware(RateLimit, per_minute=settings.rate_limit_per_minute)
    app.include_router(api_router, prefix=API_PREFIX)
    _serve_webapp(app, settings.webapp_dir)
    return app


def _serve_webapp(app: FastAPI, webapp_dir: Path) -> None:
    """The built editor at ``/`` (after the API routes, which take precedence), gzipped.

    Without a build, ``/`` answers 503 with the command that builds it.
    """
    if (webapp_dir / "index.html").is_file():
        static = StaticFiles(directory=webapp_dir, html=True)
        app.mount("/", GZipMiddleware(static, minimum_size=1024), name="webapp")
        return

    @app.get("/", include_in_schema=False)
    async def _unbuilt() -> HTMLResponse:
        return HTMLResponse(
            "<h1>Robobarista</h1><p>The editor is not built: run <code>./scripts/start</code> "
            f"(or <code>npm ci && npm run build</code> in <code>webapp/</code>); expected "
            f"<code>{webapp_dir}/index.html</code>. The API is at <a href='/docs'>/docs</a>.</p>",
            status_code=503,
        )
