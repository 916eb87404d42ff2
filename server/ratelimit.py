"""Rate limits, on the ``limits`` library, keyed on what the client cannot choose.

    Limiter                      hit / check / clear one limit for (scope, key)
    make_storage(settings, e)    where counters live: memory, the database, Redis
    DatabaseStorage              a ``limits`` storage on the ``rate_limits`` table
    enforce(request, ...)        for routes: one request of a scope by a key, else 429
    per_address(scope, limit)    the same as a dependency, keyed on the client address
    RequestRateLimit             ASGI middleware: every request, per client address

Keys are the client's address (``server.proxy``: the trusted proxy's header only when
configured), an account name, an API key id — never a header the client makes up.
Windows are fixed (``limits``' FixedWindowRateLimiter); a limit string may hold
several windows, "5/minute;20/hour", and each must have room.

The counters must be shared by every process that serves a deployment, or each
process would allow the limit again: the database (one table, atomic upserts) or
Redis. Memory is right only for one process; "auto" picks it for SQLite (one process
writes a SQLite file) and the database otherwise.
"""

from __future__ import annotations

import hashlib
import random
import time
from collections.abc import Callable, Sequence
from functools import lru_cache
from typing import cast

import anyio.to_thread
from fastapi import Request
from fastapi.responses import JSONResponse
from limits import RateLimitItem, parse_many
from limits.storage import MemoryStorage, Storage, storage_from_string
from limits.strategies import FixedWindowRateLimiter
from sqlalchemy import Engine, Table, case, delete, select
from sqlalchemy.dialects import postgresql, sqlite
from sqlalchemy.exc import SQLAlchemyError
from starlette.types import ASGIApp, Receive, Scope, Send

from server.config import Settings
from server.errors import RateLimitedError
from server.models import RateLimitCounter
from server.proxy import TrustedProxy

_table = cast(Table, RateLimitCounter.__table__)


class DatabaseStorage(Storage):
    """Fixed-window counters in the ``rate_limits`` table: one atomic upsert a hit
    (``INSERT ... ON CONFLICT DO UPDATE ... RETURNING``, SQLite and PostgreSQL), so
    processes and hosts that share the database share the limits."""

    STORAGE_SCHEME = None

    def __init__(self, engine: Engine) -> None:
        super().__init__()
        self.engine = engine
        self.insert = postgresql.insert if engine.dialect.name == "postgresql" else sqlite.insert

    @property
    def base_exceptions(self) -> type[Exception]:
        return SQLAlchemyError

    def incr(self, key: str, expiry: int, amount: int = 1) -> int:
        now = time.time()
        table = _table.c
        fresh = table.expires_at <= now
        insert = self.insert(_table).values(key=key, count=amount, expires_at=now + expiry)
        upsert = insert.on_conflict_do_update(
            index_elements=[table.key],
            set_={
                "count": case((fresh, amount), else_=table.count + amount),
                "expires_at": case((fresh, now + expiry), else_=table.expires_at),
            },
        ).returning(table.count)
        with self.engine.begin() as connection:
            count = int(connection.execute(upsert).scalar_one())
            if random.random() < 0.001:  # now and then, forget windows long over
                connection.execute(delete(_table).where(table.expires_at < now - 3600))
        return count

    def _row(self, key: str) -> tuple[int, float] | None:
        with self.engine.connect() as connection:
            row = connection.execute(
                select(_table.c.count, _table.c.expires_at).where(
                    _table.c.key == key, _table.c.expires_at > time.time()
                )
            ).first()
        return None if row is None else (int(row[0]), float(row[1]))

    def get(self, key: str) -> int:
        row = self._row(key)
        return 0 if row is None else row[0]

    def get_expiry(self, key: str) -> float:
        row = self._row(key)
        return time.time() if row is None else row[1]

    def check(self) -> bool:
        try:
            with self.engine.connect() as connection:
                connection.execute(select(1))
        except SQLAlchemyError:
            return False
        return True

    def reset(self) -> int | None:
        with self.engine.begin() as connection:
            return connection.execute(delete(_table)).rowcount

    def clear(self, key: str) -> None:
        with self.engine.begin() as connection:
            connection.execute(delete(_table).where(_table.c.key == key))


def make_storage(settings: Settings, engine: Engine) -> Storage:
    """The storage named by ``settings.rate_limit_storage`` (see the module's docstring)."""
    choice = settings.rate_limit_storage
    if choice == "auto":
        choice = "memory" if engine.dialect.name == "sqlite" else "database"
    if choice == "memory":
        return MemoryStorage()
    if choice == "database":
        return DatabaseStorage(engine)
    storage = storage_from_string(choice)
    if not isinstance(storage, Storage):  # an asyncio storage ("async+redis://")
        raise ValueError(f"rate_limit_storage {choice!r}: use a synchronous storage URL")
    return storage


@lru_cache(maxsize=256)
def parse_limit(limit: str) -> tuple[RateLimitItem, ...]:
    """ "5/minute;20/hour" → its windows (cached); ValueError if it is not one."""
    return tuple(parse_many(limit))


def _identifier(key: str) -> str:
    """Keys stay short in storage: long ones (a user-supplied name) by their hash."""
    return key if len(key) <= 64 else hashlib.sha256(key.encode()).hexdigest()


class Limiter:
    """Hits and checks of limits in one storage (fixed windows)."""

    def __init__(self, storage: Storage) -> None:
        self.storage = storage
        self.strategy = FixedWindowRateLimiter(storage)
        #: Whether a call may wait on I/O (then keep it off the event loop).
        self.blocking = not isinstance(storage, MemoryStorage)

    def _retry_after(self, item: RateLimitItem, scope: str, key: str) -> int:
        reset = self.strategy.get_window_stats(item, scope, key).reset_time
        return max(1, int(reset - time.time()) + 1)

    def hit(self, scope: str, key: str, items: Sequence[RateLimitItem]) -> int | None:
        """Count one request in every window; the seconds to wait if one is full, else
        None."""
        key = _identifier(key)
        full = [item for item in items if not self.strategy.hit(item, scope, key)]
        return max((self._retry_after(i, scope, key) for i in full), default=None)

    def check(self, scope: str, key: str, items: Sequence[RateLimitItem]) -> int | None:
        """Like :meth:`hit` without counting: whether one more request would pass."""
        key = _identifier(key)
        full = [item for item in items if not self.strategy.test(item, scope, key)]
        return max((self._retry_after(i, scope, key) for i in full), default=None)

    def clear(self, scope: str, key: str, items: Sequence[RateLimitItem]) -> None:
        for item in items:
            self.strategy.clear(item, scope, _identifier(key))


def refusal(scope: str, limit: str, retry_after_s: int) -> RateLimitedError:
    return RateLimitedError(
        f"too many requests ({scope}): at most {limit.replace(';', ', ')}; "
        f"retry in {retry_after_s} s",
        retry_after_s,
    )


def limiter_of(request: Request) -> Limiter:
    limiter: Limiter = request.app.state.limiter
    return limiter


def client_address(request: Request) -> str:
    """The client's address of a request (trusted proxy rules, ``server.proxy``)."""
    proxy: TrustedProxy = request.app.state.proxy
    return proxy.client_address(request.scope)


def enforce(request: Request, *, scope: str, key: str, limit: str) -> None:
    """Count one request of ``scope`` (e.g. "predict") by ``key`` (e.g. an API key id)
    against ``limit`` ("60/minute", several windows: "10/second;600/hour"); over it,
    :class:`RateLimitedError` (429 with Retry-After).

    Blocking (the storage may be the database): call it from a sync route or
    dependency, before the request writes anything.
    """
    wait = limiter_of(request).hit(scope, key, parse_limit(limit))
    if wait is not None:
        raise refusal(scope, limit, wait)


def per_address(scope: str, limit: str) -> Callable[[Request], None]:
    """A dependency: ``enforce`` keyed on the client address.

    ``@router.post(..., dependencies=[Depends(per_address("export", "10/minute"))])``
    """
    parse_limit(limit)  # a wrong limit fails at import, not at the first request

    def dependency(request: Request) -> None:
        enforce(request, scope=scope, key=client_address(request), limit=limit)

    return dependency


class RequestRateLimit:
    """At most ``per_minute`` requests per client address a minute, else 429."""

    def __init__(self, app: ASGIApp, limiter: Limiter, proxy: TrustedProxy, per_minute: int):
        self.app = app
        self.limiter = limiter
        self.proxy = proxy
        self.per_minute = per_minute
        self.items = parse_limit(f"{per_minute}/minute") if per_minute else ()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not self.items:
            await self.app(scope, receive, send)
            return
        address = self.proxy.client_address(scope)
        if self.limiter.blocking:
            wait = await anyio.to_thread.run_sync(self.limiter.hit, "requests", address, self.items)
        else:
            wait = self.limiter.hit("requests", address, self.items)
        if wait is not None:
            response = JSONResponse(
                {"detail": f"too many requests: at most {self.per_minute} a minute"},
                status_code=429,
                headers={"Retry-After": str(wait)},
            )
            await response(scope, receive, send)
            return
        await self.app(scope, receive, send)
