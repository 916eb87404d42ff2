"""Issue 24.4: a junk ``Authorization: Bearer junk`` header raised the body limit of
``POST /api/v1/admin/scenes`` to 256 MB for anonymous callers: the server read the
whole body, then answered 403.

Against the real server (``robobarista serve`` under uvicorn, in a child process, on
SQLite and PostgreSQL: a genuine token is one whose account the database holds), its
ordinary limit ``MAX_REQUEST_BYTES`` made small: only a genuine admin token gets the
upload limit, decided before a byte of the body is read.
"""

from __future__ import annotations

import select
import socket
import time
from collections.abc import Iterator
from pathlib import Path
from unittest import mock

import httpx2 as httpx
import pytest
from itsdangerous import URLSafeTimedSerializer
from pydantic import SecretStr

from robobarista_core.pointcloud_io import CloudFormat
from server.config import Settings
from server.harness import LocalPlatform
from server.security import make_admin_token
from tests.server.conftest import SECRET, EmptyDatabases
from tests.server.scans import scan_bytes
from tests.server.security.raw_http import read_until_closed

LIMIT = 200_000  # ROBOBARISTA_MAX_REQUEST_BYTES; the scene file below is ~4 times as big
PASSWORD = "admin-password-for-tests"
SCENES = "/api/v1/admin/scenes"
BOUNDARY = "robobarista-test-boundary"


@pytest.fixture(scope="module")
def platform(databases: EmptyDatabases, template_url: str) -> Iterator[LocalPlatform]:
    url = databases.new(template=template_url)
    settings = {
        "ROBOBARISTA_WEBAPP_DIR": "/nonexistent",
        "ROBOBARISTA_SECRET_KEY": SECRET,
        "ROBOBARISTA_FIRST_ADMIN_PASSWORD": PASSWORD,
        "ROBOBARISTA_MAX_REQUEST_BYTES": str(LIMIT),
    }
    try:
        with LocalPlatform(settings=settings, database_url=url) as running:
            yield running
    finally:
        databases.drop(url)


def _signing(tmp_path: Path) -> Settings:
    return Settings(environment="test", data_dir=tmp_path, secret_key=SecretStr(SECRET))


def not_genuine_tokens(tmp_path: Path) -> dict[str, str]:
    """Bearer tokens that are not a genuine admin's, each for its own reason."""
    settings = _signing(tmp_path)
    thirteen_hours_ago = time.time() - 13 * 3600  # admin tokens live 12 h
    with mock.patch("time.time", return_value=thirteen_hours_ago):
        expired = make_admin_token(settings=settings, admin_id=1, version=0)
    forged = URLSafeTimedSerializer("another-key-0123456789abcdefghij", salt="admin")
    return {
        "junk": "junk",
        "forged": str(forged.dumps({"a": 1})),
        "expired": expired,
        "no such admin": make_admin_token(settings=settings, admin_id=999_999, version=0),
        "revoked": make_admin_token(settings=settings, admin_id=1, version=1_000_000),
    }


def genuine_token(platform: LocalPlatform) -> str:
    response = httpx.post(
        f"{platform.base_url}/api/v1/admin/login",
        json={"username": "admin", "password": PASSWORD},
        timeout=30,
    )
    assert response.status_code == 200, response.text
    return str(response.json()["access_token"])


def upload(platform: LocalPlatform, token: str, data: bytes) -> httpx.Response:
    return httpx.post(
        f"{platform.base_url}{SCENES}",
        headers={"Authorization": f"Bearer {token}"},
        files={"file": ("scan.ply", data, "application/octet-stream")},
        data={"object": f"upload-{time.monotonic_ns()}"},
        timeout=120,
    )


def head(token: str, framing: str) -> bytes:
    return (
        f"POST {SCENES} HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {token}\r\n"
        f"Content-Type: multipart/form-data; boundary={BOUNDARY}\r\n{framing}\r\n\r\n"
    ).encode()


def test_the_upload_limit_is_a_genuine_admins_and_decided_before_the_body(
    platform: LocalPlatform, tmp_path: Path
) -> None:
    scene = scan_bytes(CloudFormat.PLY_ASCII)
    assert len(scene) > LIMIT
    for reason, token in not_genuine_tokens(tmp_path).items():
        # a declared length over the ordinary limit: answered before any body is sent
        with socket.create_connection(("127.0.0.1", platform.port)) as sock:
            sock.sendall(head(token, "Content-Length: 50000000"))
            answer = read_until_closed(sock)
        assert answer.startswith(b"HTTP/1.1 413"), (reason, answer[:300])
        assert f"over {LIMIT} bytes".encode() in answer, reason
        refused = upload(platform, token, scene)
        assert refused.status_code == 413, (reason, refused.text)
    # a genuine admin's token: the big scene is stored
    stored = upload(platform, genuine_token(platform), scene)
    assert stored.status_code == 201, stored.text
    assert stored.json()["object"]["name"].startswith("upload-")


def test_a_chunked_body_with_a_junk_token_is_read_no_further_than_the_ordinary_limit(
    platform: LocalPlatform,
) -> None:
    total = 16 << 20  # 80 times the ordinary limit, far under the upload limit
    chunk = b" " * (64 << 10)
    frame = b"%x\r\n%s\r\n" % (len(chunk), chunk)
    sent = 0
    with socket.create_connection(("127.0.0.1", platform.port)) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 64 << 10)
        sock.settimeout(30)
        sock.sendall(head("junk", "Transfer-Encoding: chunked"))
        try:
            while sent < total and not select.select([sock], [], [], 0)[0]:
                sock.sendall(frame)
                sent += len(chunk)
            if sent >= total:
                sock.sendall(b"0\r\n\r\n")  # the body's end
        except (BrokenPipeError, ConnectionResetError):
            pass  # the server answered and closed while the client was still sending
        answer = read_until_closed(sock)
    assert answer.startswith(b"HTTP/1.1 413"), answer[:300]
    assert sent < total, "the server read the whole body"
