"""Issue 24.1: two anonymous TCP connections froze the whole API. Each sent
``POST /api/v1/sessions`` with ``Content-Length: 100``, then ``{``, then nothing: the
request took one of the two slots of the app while it waited for its body, and
``/utils/health`` answered only when the sockets closed (never timed out by the server).

Against the real server (``robobarista serve`` under uvicorn, in a child process on
127.0.0.1), its deadlines made short: a stalled or dribbled head or body is answered 408
and closed, and one address cannot open more than its share of connections. Clients
bind 127.0.0.x source addresses of their own (Linux routes all of 127/8 to loopback),
so that each test's connections are counted apart from the harness' health checks.
"""

from __future__ import annotations

import select
import socket
import time
from collections.abc import Iterator

import pytest

from server.harness import LocalPlatform
from tests.server.security.raw_http import read_until_closed

IDLE_S = 3.0  # ROBOBARISTA_READ_IDLE_TIMEOUT_S
HEADER_S = 8.0
BODY_S = 6.0
PER_ADDRESS = 5
#: Between the bytes a dribbling client sends: well inside the idle deadline.
DRIBBLE_S = 0.5
#: A partial body: the head of an entry with Content-Length 100, and the first byte.
STALLED_BODY = (
    b"POST /api/v1/sessions HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
    b"Content-Length: 100\r\n\r\n{"
)
HEALTH = b"GET /api/v1/utils/health HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"


@pytest.fixture(scope="module")
def platform() -> Iterator[LocalPlatform]:
    settings = {
        "ROBOBARISTA_WEBAPP_DIR": "/nonexistent",
        "ROBOBARISTA_READ_IDLE_TIMEOUT_S": str(IDLE_S),
        "ROBOBARISTA_HEADER_TIMEOUT_S": str(HEADER_S),
        "ROBOBARISTA_BODY_TIMEOUT_S": str(BODY_S),
        "ROBOBARISTA_BODY_MIN_RATE": "0",  # the body's deadline is BODY_S, whatever it sends
        "ROBOBARISTA_MAX_CONNECTIONS_PER_ADDRESS": str(PER_ADDRESS),
    }
    with LocalPlatform(settings=settings) as running:
        yield running


def connect(platform: LocalPlatform, source: str) -> socket.socket:
    sock = socket.socket()
    sock.bind((source, 0))
    sock.connect(("127.0.0.1", platform.port))
    return sock


def is_open(sock: socket.socket) -> bool:
    """Whether the server has neither answered nor closed the connection."""
    readable, _, _ = select.select([sock], [], [], 0)
    return not readable


def health(platform: LocalPlatform, source: str) -> bytes:
    with connect(platform, source) as sock:
        sock.sendall(HEALTH)
        return read_until_closed(sock)


def dribble(sock: socket.socket, data: bytes) -> int:
    """Send ``data`` a byte every DRIBBLE_S until the server answers or closes; the
    number of bytes sent."""
    for sent, byte in enumerate(data):
        if not is_open(sock):
            return sent
        try:
            sock.sendall(bytes([byte]))
        except (BrokenPipeError, ConnectionResetError):
            return sent
        time.sleep(DRIBBLE_S)
    return len(data)


def test_stalled_bodies_do_not_stop_the_api(platform: LocalPlatform) -> None:
    stalled = [connect(platform, "127.0.0.2") for _ in range(3)]  # more than the 2 slots
    try:
        for sock in stalled:
            sock.sendall(STALLED_BODY)
        answer = health(platform, "127.0.0.3")
        assert answer.startswith(b"HTTP/1.1 200"), answer
        # answered while the stalled requests were still waiting for their bodies
        assert all(is_open(sock) for sock in stalled)
        for sock in stalled:  # then each is answered 408 and closed
            assert read_until_closed(sock).startswith(b"HTTP/1.1 408")
    finally:
        for sock in stalled:
            sock.close()


def test_a_stalled_head_is_answered_408_and_closed(platform: LocalPlatform) -> None:
    with connect(platform, "127.0.0.4") as sock:
        sock.sendall(b"GET /api/v1/utils/health HTTP/1.1\r\nHost: x\r\nX-Half: ")
        answer = read_until_closed(sock)
    assert answer.startswith(b"HTTP/1.1 408"), answer
    assert b"head did not arrive in time" in answer


def test_a_dribbled_head_is_closed_at_the_header_deadline(platform: LocalPlatform) -> None:
    head = b"GET /api/v1/utils/health HTTP/1.1\r\nHost: x\r\n" + b"X-Slow: a\r\n" * 20 + b"\r\n"
    with connect(platform, "127.0.0.5") as sock:
        sent = dribble(sock, head)
        answer = read_until_closed(sock)
    assert sent < len(head), "the server waited for the whole head"
    assert answer.startswith(b"HTTP/1.1 408"), answer


def test_a_dribbled_body_is_answered_408_at_the_body_deadline(platform: LocalPlatform) -> None:
    with connect(platform, "127.0.0.6") as sock:
        sock.sendall(STALLED_BODY)
        sent = dribble(sock, b" " * 99)
        answer = read_until_closed(sock)
    assert sent < 99, "the server waited for the whole body"
    assert answer.startswith(b"HTTP/1.1 408"), answer
    assert b"body did not arrive in time" in answer


def test_an_address_over_its_connections_is_refused_and_others_are_not(
    platform: LocalPlatform,
) -> None:
    held = [connect(platform, "127.0.0.7") for _ in range(PER_ADDRESS)]
    try:
        for sock in held:  # each inside a request of its own (its head not complete yet)
            sock.sendall(b"GET /api/v1/utils/health HTTP/1.1\r\n")
        with connect(platform, "127.0.0.7") as extra:
            refused = read_until_closed(extra)
        assert refused.startswith(b"HTTP/1.1 503"), refused
        assert b"too many connections" in refused
        assert health(platform, "127.0.0.8").startswith(b"HTTP/1.1 200")  # another address
        for sock in held:  # the held ones are served as usual
            sock.sendall(b"Host: x\r\nConnection: close\r\n\r\n")
            assert read_until_closed(sock).startswith(b"HTTP/1.1 200")
    finally:
        for sock in held:
            sock.close()
    # their connections closed (the server's count follows at once), the address may
    # connect again
    for _ in range(20):
        again = health(platform, "127.0.0.7")
        if not again.startswith(b"HTTP/1.1 503"):
            break
        time.sleep(0.1)
    assert again.startswith(b"HTTP/1.1 200"), again
