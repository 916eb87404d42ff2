"""Connections that cannot hold the server: read deadlines, and a bound per address.

uvicorn hands a request to the app once its head is parsed, and never times out a
connection that is still sending one (its keep-alive timer runs only between
requests), nor a body that stops half-way. ``guarded_protocol(settings)`` is
uvicorn's httptools protocol (the one ``serve`` runs; httptools is a dependency) with
one timer per connection, after Apache's ``mod_reqtimeout`` (``header=``, ``body=``,
``MinRate=``):

- a request's head must be complete within ``header_timeout_s`` of its first byte,
  its body within ``body_timeout_s`` of its head plus one second per ``body_min_rate``
  bytes received (a large upload at a sound rate goes on);
- inside a request no silence may last over ``read_idle_timeout_s``;
- a missed deadline is answered 408 (unless the request's answer has begun) and the
  connection closed; a connection that sends nothing at all is closed, without an
  answer, ``header_timeout_s`` after it opened or after its last answer.

A request is handed to the app at its head, but ``server.main.BodyLimit`` reads the
body whole before the request takes a slot of ``ConcurrencyLimit``: a slow body holds
only its connection, and these deadlines end it.

At most ``max_connections_per_address`` connections are open per TCP peer; the next
are answered 503 and closed at once. Behind a reverse proxy every connection comes
from the proxy, so a peer among ``trusted_proxies`` is not bounded when
``forwarded_header`` is set: the proxy bounds its clients (server/README.md).
"""

from __future__ import annotations

import asyncio
import enum
import json
import logging
from collections import Counter
from typing import Any, ClassVar

from uvicorn.config import Config
from uvicorn.protocols.http.httptools_impl import STATUS_LINE, HttpToolsProtocol
from uvicorn.server import ServerState

from server.config import Settings
from server.proxy import TrustedProxy

log = logging.getLogger("uvicorn.error")


class Phase(enum.Enum):
    WAITING = "waiting"  # for the first byte of a request
    HEAD = "head"
    BODY = "body"
    ANSWERING = "answering"  # the request is whole: the app's time, no deadline


class ConnectionGuard:
    """The deadlines of the settings, and the open connections per address (one
    guard per server)."""

    def __init__(self, settings: Settings) -> None:
        self.idle_s = settings.read_idle_timeout_s
        self.header_s = settings.header_timeout_s
        self.body_s = settings.body_timeout_s
        self.min_rate = settings.body_min_rate
        self.per_address = settings.max_connections_per_address
        self.proxy = TrustedProxy(settings) if settings.forwarded_header else None
        self.open: Counter[str] = Counter()

    def bounds(self, host: str | None) -> bool:
        """Whether connections from ``host`` are counted (not a trusted proxy's)."""
        if host is None or not self.per_address:
            return False
        return self.proxy is None or not self.proxy.trusts(host)

    def admit(self, host: str) -> bool:
        """Count a new connection from ``host``; False when it would be one too many."""
        if self.open[host] >= self.per_address:
            return False
        self.open[host] += 1
        return True

    def release(self, host: str) -> None:
        self.open[host] -= 1
        if self.open[host] <= 0:
            del self.open[host]


class GuardedProtocol(HttpToolsProtocol):
    """uvicorn's httptools protocol with the guard's deadlines and bound."""

    guard: ClassVar[ConnectionGuard]

    def __init__(
        self,
        config: Config,
        server_state: ServerState,
        app_state: dict[str, Any],
        _loop: asyncio.AbstractEventLoop | None = None,
    ) -> None:
        super().__init__(config, server_state, app_state, _loop)
        self._timer: asyncio.TimerHandle | None = None
        self._timer_at = 0.0
        self._phase = Phase.WAITING
        self._since = self._last = 0.0  # when the phase began, when the last byte came
        self._received = 0  # bytes of the body so far
        self._counted: str | None = None  # the address whose count this connection holds
        self._refused = False

    # -- the connection --------------------------------------------------------------
    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        host = self.client[0] if self.client else None
        if host is not None and self.guard.bounds(host):
            if not self.guard.admit(host):
                self._refused = True
                log.warning("%s: over %d connections from one address: 503", host,
                            self.guard.per_address)  # fmt: skip
                self._answer(503, "too many connections from your address", retry_after=True)
                return
            self._counted = host
        self._enter(Phase.WAITING)

    def connection_lost(self, exc: Exception | None) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        if self._counted is not None:
            self.guard.release(self._counted)
            self._counted = None
        super().connection_lost(exc)

    def data_received(self, data: bytes) -> None:
        if self._refused:
            return
        self._last = self.loop.time()
        if self._phase is Phase.BODY:
            self._received += len(data)
        super().data_received(data)

    # -- the parser's steps (httptools calls these on the protocol) --------------------
    def on_message_begin(self) -> None:
        super().on_message_begin()
        self._enter(Phase.HEAD)

    def on_headers_complete(self) -> None:
        super().on_headers_complete()
        self._received = 0
        self._enter(Phase.BODY)

    def on_message_complete(self) -> None:
        super().on_message_complete()
        self._enter(Phase.ANSWERING)

    def on_response_complete(self) -> None:
        super().on_response_complete()
        # a pipelined request may be parsed already (then its phase stands)
        if self._phase is Phase.ANSWERING and (self.cycle is None or self.cycle.response_complete):
            self._enter(Phase.WAITING)

    # -- the deadlines ---------------------------------------------------------------
    def _enter(self, phase: Phase) -> None:
        self._phase = phase
        self._since = self._last = self.loop.time()
        if phase is Phase.ANSWERING:
            if self._timer is not None:
                self._timer.cancel()
                self._timer = None
            return
        deadline = self._deadline()
        if self._timer is None or self._timer_at > deadline:
            self._arm(deadline)

    def _deadline(self) -> float:
        guard = self.guard
        if self._phase is Phase.WAITING:
            return self._since + guard.header_s
        if self._phase is Phase.HEAD:
            total = self._since + guard.header_s
        else:
            grace = self._received / guard.min_rate if guard.min_rate else 0.0
            total = self._since + guard.body_s + grace
        return min(total, self._last + guard.idle_s)

    def _arm(self, at: float) -> None:
        if self._timer is not None:
            self._timer.cancel()
        self._timer_at = at
        self._timer = self.loop.call_at(at, self._check)

    def _check(self) -> None:
        self._timer = None
        if self.transport.is_closing() or self._phase is Phase.ANSWERING:
            return
        now = self.loop.time()
        earlier = self.cycle is not None and not self.cycle.response_complete
        if self.flow.read_paused or (self._phase is not Phase.BODY and earlier):
            # the server's own doing (its back-pressure, or a pipelined request behind
            # one still being answered), not the client's silence
            self._last = now
            self._arm(now + self.guard.idle_s)
            return
        deadline = self._deadline()
        if now < deadline:
            self._arm(deadline)
            return
        self._expire()

    def _expire(self) -> None:
        if self._phase is Phase.WAITING:
            self.transport.close()  # nothing was asked: nothing to answer
            return
        what = "head" if self._phase is Phase.HEAD else "body"
        cycle = self.cycle if self._phase is Phase.BODY else None
        peer = self.client[0] if self.client else "?"
        log.info("%s: the request's %s did not arrive in time: 408", peer, what)
        if cycle is None or not cycle.response_started:
            self._answer(408, f"the request's {what} did not arrive in time")
        if cycle is not None:  # the app, waiting for the body, sees the client leave
            cycle.disconnected = True
            cycle.message_event.set()
        self.transport.close()

    def _answer(self, status: int, detail: str, *, retry_after: bool = False) -> None:
        """A JSON answer written straight to the socket, then the connection closed."""
        body = json.dumps({"detail": detail}).encode()
        lines = [STATUS_LINE[status]]
        lines += [b"%s: %s\r\n" % header for header in self.server_state.default_headers]
        lines += [
            b"content-type: application/json\r\n",
            b"content-length: %d\r\n" % len(body),
            b"x-content-type-options: nosniff\r\n",
            *([b"retry-after: 10\r\n"] if retry_after else []),
            b"connection: close\r\n\r\n",
            body,
        ]
        self.transport.write(b"".join(lines))
        self.transport.close()


def guarded_protocol(settings: Settings) -> type[GuardedProtocol]:
    """The protocol class for ``uvicorn.Config(http=...)``, with its own guard."""
    guard = ConnectionGuard(settings)
    return type("GuardedProtocol", (GuardedProtocol,), {"guard": guard})
