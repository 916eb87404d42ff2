"""``create_app(settings)``: the FastAPI application."""

from __future__ import annotations

import asyncio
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
from starlette.types import ASGIApp, Receive, Scope, Send

from server.api.bodies import BodyLimit, admin_check
from server.api.docs import mount_docs
from server.api.main import api_router
from server.api.security_headers import SecurityHeaders
from server.blobstore import BlobNotFoundError, BlobStore
from server.config import Settings, get_settings
from server.db import make_engine, make_session_factory
from server.errors import InvalidInputError, RateLimitedError, ServiceError
from server.proxy import TrustedProxy
from server.ratelimit import Limiter, RequestRateLimit, make_storage
from server.services.predictions import ServingModel
from server.services.quality import QualityCache

API_PREFIX = "/api/v1"
#: The one route that takes bodies over ``max_request_bytes``: an admin's scene file
#: (``api.bodies.BodyLimit``: only with a genuine admin token).
SCENE_UPLOAD_PATH = f"{API_PREFIX}/admin/scenes"


class ConcurrencyLimit:
    """At most ``limit`` requests inside the app at once; the others wait their turn.

    A request holds a pooled database connection from its first query until its
    session closes, and runs its handlers on uvicorn's 40 worker threads. With more
    requests inside than threads or connections, each side can wait for the other
    (connections held by requests waiting for a thread, threads waiting for a
    connection). Keeping ``limit`` below both makes that impossible; the queue is on
    the event loop, where waiting costs nothing. A request takes its slot with its body
    read whole (``BodyLimit``, outside this): a client that sends slowly holds none.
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


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    """The serving model's poller runs while the app serves (see services/predictions);
    at shutdown the pooled database connections are closed."""
    app.state.serving.start()
    try:
        yield
    finally:
        app.state.serving.stop()
        app.state.engine.dispose()


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or get_settings()
    app = FastAPI(
        title="Robobarista",
        summary="Crowd-sourced manipulation demonstrations for household object parts",
        # The schema is served where the docs are (not in production unless asked for);
        # ``robobarista openapi`` writes it from the code either way (the editor's types).
        openapi_url=f"{API_PREFIX}/openapi.json" if settings.docs_served else None,
        docs_url=None,  # server.api.docs: from the app's own files
        redoc_url=None,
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
    app.state.proxy = proxy = TrustedProxy(settings)
    app.state.limiter = limiter = Limiter(make_storage(settings, engine))
    app.state.quality_cache = QualityCache()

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
        headers = (
            {"Retry-After": str(error.retry_after_s)}
            if isinstance(error, RateLimitedError)
            else None
        )
        return JSONResponse(
            {"detail": error.message}, status_code=error.status_code, headers=headers
        )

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
    app.add_middleware(
        BodyLimit,
        limit=settings.max_request_bytes,
        uploads={SCENE_UPLOAD_PATH: settings.max_scene_upload_bytes},
        is_admin=admin_check(settings, app.state.session_factory),
    )
    app.add_middleware(
        RequestRateLimit,
        limiter=limiter,
        proxy=proxy,
        per_minute=settings.rate_limit_per_minute,
    )
    app.add_middleware(SecurityHeaders, settings=settings, proxy=proxy)  # outermost: on all
    app.include_router(api_router, prefix=API_PREFIX)
    mount_docs(app, settings)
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
            f"<code>{webapp_dir}/index.html</code>. The API's schema: "
            "<a href='/api/v1/openapi.json'>/api/v1/openapi.json</a>.</p>",
            status_code=503,
        )
