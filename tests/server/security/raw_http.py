"""Raw sockets to a real server, for the tests of what the server does with bytes."""

from __future__ import annotations

import socket


def read_until_closed(sock: socket.socket, timeout_s: float = 30.0) -> bytes:
    """Everything the server sends until it closes the connection (a reset counts as
    closed); fails if it is still open after ``timeout_s``."""
    sock.settimeout(timeout_s)
    data = b""
    try:
        while chunk := sock.recv(65536):
            data += chunk
    except ConnectionResetError:
        pass
    return data
