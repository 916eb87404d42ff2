"""Request bodies read whole, within their limit, before the app sees the request.

``BodyLimit`` (ASGI middleware, outside ``server.main.ConcurrencyLimit``) decides the
limit of a request from its head — the larger upload limit only for a genuine admin
token — then reads the body: a client that sends it slowly holds its connection
(whose read deadlines are ``server.connections``'), never a slot of the app. Bodies
over ``SPOOL_BYTES`` wait in a temporary file (``SpooledTemporaryFile``), so memory
stays bounded whatever the size; the app then receives the body in chunks.
"""

from __future__ import annotations

import tempfile
from collections.abc import Awaitable, Callable, Iterator, Mapping
from typing import IO

import anyio.to_thread
from fastapi.responses import JSONResponse
from fastapi.security.utils import get_authorization_scheme_param
from sqlalchemy.orm import Session, sessionmaker
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from server.api.deps import admin_of_token
from server.config import Settings

#: A body over this many bytes waits in a temporary file (in ``TMPDIR``), not in memory.
SPOOL_BYTES = 256 * 1024
#: The chunks in which a spooled body is handed to the app.
REPLAY_CHUNK_BYTES = 64 * 1024

#: Whether a bearer token is a genuine admin's (awaited before the body is read).
AdminCheck = Callable[[str], Awaitable[bool]]


def admin_check(settings: Settings, sessions: sessionmaker[Session]) -> AdminCheck:
    """``deps.admin_of_token`` on a session of its own, in a worker thread (it may query
    the database; a token that does not verify never does)."""

    def check(token: str) -> bool:
        with sessions() as db:
            return admin_of_token(db=db, settings=settings, token=token) is not None

    async def genuine(token: str) -> bool:
        return await anyio.to_thread.run_sync(check, token)

    return genuine


class BodyLimit:
    """Refuse request bodies over ``limit`` bytes with 413 before they are read whole;
    read the others whole before handing the request on.

    ``uploads``: paths that take larger bodies — for a POST whose bearer token is a
    genuine admin's (``is_admin``), decided before a byte of the body is read. A junk,
    forged or expired token gets the ordinary limit, so it cannot make the server take
    a big body only to refuse it. A declared Content-Length over the limit is 413 at
    once, a chunked body at the first chunk over it; both close the connection, the
    rest is never read.
    """

    def __init__(
        self,
        app: ASGIApp,
        limit: int,
        uploads: Mapping[str, int] | None = None,
        is_admin: AdminCheck | None = None,
    ) -> None:
        self.app = app
        self.limit = limit
        self.uploads = dict(uploads or {})
        self.is_admin = is_admin

    async def _limit_of(self, scope: Scope, headers: Mapping[bytes, bytes]) -> int:
        upload = self.uploads.get(scope.get("path", ""))
        if upload is None or scope.get("method") != "POST" or self.is_admin is None:
            return self.limit
        scheme, token = get_authorization_scheme_param(
            headers.get(b"authorization", b"").decode("latin-1")
        )
        if scheme.lower() != "bearer" or not token or not await self.is_admin(token):
            return self.limit
        return upload

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers", []))
        limit = await self._limit_of(scope, headers)
        declared = headers.get(b"content-length")
        if declared is not None and (not declared.isdigit() or int(declared) > limit):
            await _too_large(limit)(scope, receive, send)
            return
        first = await receive()
        if first["type"] != "http.request":  # the client went away
            return
        if not first.get("more_body", False):  # the whole body at once (most requests)
            if len(first.get("body", b"")) > limit:
                await _too_large(limit)(scope, receive, send)
                return
            await self.app(scope, _replay(iter([first]), receive), send)
            return
        with tempfile.SpooledTemporaryFile(max_size=SPOOL_BYTES) as body:
            message = first
            size = 0
            while True:
                chunk = message.get("body", b"")
                size += len(chunk)
                if size > limit:
                    await _too_large(limit)(scope, receive, send)
                    return
                body.write(chunk)
                if not message.get("more_body", False):
                    break
                message = await receive()
                if message["type"] != "http.request":
                    return
            body.seek(0)
            await self.app(scope, _replay(_chunks(body), receive), send)


def _chunks(body: IO[bytes]) -> Iterator[Message]:
    chunk = body.read(REPLAY_CHUNK_BYTES)
    while True:
        following = body.read(REPLAY_CHUNK_BYTES)
        yield {"type": "http.request", "body": chunk, "more_body": bool(following)}
        if not following:
            return
        chunk = following


def _replay(messages: Iterator[Message], receive: Receive) -> Receive:
    """``receive`` that gives the body read already, then the client's own messages
    (its disconnect)."""

    async def replay() -> Message:
        message = next(messages, None)
        return message if message is not None else await receive()

    return replay


def _too_large(limit: int) -> JSONResponse:
    return JSONResponse(
        {"detail": f"request body over {limit} bytes"},
        status_code=413,
        headers={"Connection": "close"},  # the rest of the body is never read
    )
