"""Clients for the security tests: a browser-like one that keeps Secure cookies
(https://testserver), and apps built on changed settings."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from fastapi.testclient import TestClient

from server.config import Settings
from server.main import create_app

#: The TCP peer of requests from the test client: a local proxy's address.
PROXY_PEER = ("127.0.0.1", 50000)


@contextmanager
def app_client(settings: Settings, *, https: bool = False, **changes: Any) -> Iterator[TestClient]:
    """A client of an app on ``settings`` (with ``changes``), its requests coming from
    127.0.0.1; ``https``: a browser over TLS, which keeps and sends Secure cookies."""
    app = create_app(settings.model_copy(update=changes) if changes else settings)
    base_url = "https://testserver" if https else "http://testserver"
    try:
        with TestClient(app, base_url=base_url, client=PROXY_PEER) as client:
            yield client
    finally:
        app.state.engine.dispose()
