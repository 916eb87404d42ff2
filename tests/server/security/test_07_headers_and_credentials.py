"""Finding 7: no security headers (no CSP, nosniff, frame-ancestors, Referrer-Policy)
on ``/``, ``/assets/*``, ``/api/*``; any origin could frame the editor; ``/docs`` in
production loaded Swagger UI from a CDN on the page where admins paste tokens; the
worker token lived in sessionStorage (a script of the page could read it)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from pydantic import SecretStr

from server.config import Settings
from tests.server.helpers import invite_entry, mturk_entry
from tests.server.security.conftest import app_client


@pytest.fixture
def webapp(tmp_path: Path) -> Path:
    dist = tmp_path / "dist"
    (dist / "assets").mkdir(parents=True)
    (dist / "index.html").write_text("<!doctype html><title>editor</title>")
    (dist / "assets" / "app.js").write_text("console.log('editor')")
    return dist


def _directives(policy: str) -> dict[str, list[str]]:
    parts = (d.strip().split() for d in policy.split(";") if d.strip())
    return {p[0]: p[1:] for p in parts}


def test_every_response_carries_the_security_headers(settings: Settings, webapp: Path) -> None:
    with app_client(settings, webapp_dir=webapp) as client:
        responses = [
            client.get("/"),
            client.get("/assets/app.js"),
            client.get("/assets/missing.js"),
            client.get("/api/v1/utils/health"),
            client.get("/api/v1/assignments/1"),  # 401
        ]
    for response in responses:
        headers = response.headers
        assert headers["x-content-type-options"] == "nosniff", response.url
        assert headers["referrer-policy"] == "no-referrer"
        policy = _directives(headers["content-security-policy"])
        assert policy["script-src"] == ["'self'"] and policy["style-src"] == ["'self'"]
        assert policy["frame-ancestors"] == ["'self'", *settings.frame_ancestors]
        assert "https://workersandbox.mturk.com" in policy["frame-ancestors"]
        assert "https://workersandbox.mturk.com" in policy["form-action"]
        assert policy["object-src"] == ["'none'"]
        assert "strict-transport-security" not in headers  # plain HTTP


def test_hsts_only_over_tls_directly_or_per_the_trusted_proxy(settings: Settings) -> None:
    with app_client(settings, https=True) as client:
        assert "max-age=" in client.get("/api/v1/utils/health").headers["strict-transport-security"]
    proxied: dict[str, Any] = {"forwarded_header": "X-Forwarded-For"}
    with app_client(settings, **proxied) as client:
        tls = client.get("/api/v1/utils/health", headers={"X-Forwarded-Proto": "https"})
        assert "strict-transport-security" in tls.headers
    untrusted: dict[str, Any] = {**proxied, "trusted_proxies": ["192.0.2.1"]}
    with app_client(settings, **untrusted) as client:
        claimed = client.get("/api/v1/utils/health", headers={"X-Forwarded-Proto": "https"})
        assert "strict-transport-security" not in claimed.headers


def test_docs_come_from_the_apps_own_files_and_are_off_in_production(
    settings: Settings,
) -> None:
    with app_client(settings) as client:
        page = client.get("/docs")
        assert page.status_code == 200
        sources = re.findall(r'(?:src|href)="([^"]+)"', page.text)
        assert sources and all(s.startswith("/docs/") or s == "data:," for s in sources), sources
        scripts = re.findall(r"<script([^>]*)>(.*?)</script>", page.text, re.S)
        assert scripts and all("src=" in attrs and not body.strip() for attrs, body in scripts)
        for source in sources:
            if source.startswith("/docs/"):
                asset = client.get(source)
                assert asset.status_code == 200 and "cdn" not in asset.text[:2000].lower()
        assert client.get("/redoc").status_code == 404
    production = Settings(
        environment="production",
        secret_key=SecretStr("rP0d-7q2Lk9vX4zB8nW1yT6mH3cF5gJ0sA_eUiQo"),
        data_dir=settings.data_dir,
        database_url=settings.database_url,
        blob_dir=settings.blob_dir,
    )
    with app_client(production) as client:
        assert client.get("/docs").status_code == 404
        assert client.get("/docs/files/swagger-ui-bundle.js").status_code == 404
    with app_client(production, docs_enabled=True) as client:
        assert client.get("/docs").status_code == 200


def test_the_worker_credential_is_an_httponly_cookie_and_writes_need_the_csrf_token(
    settings: Settings,
) -> None:
    with app_client(settings, https=True) as browser:
        entered = browser.post("/api/v1/sessions", json=invite_entry(settings))
        assert entered.status_code == 200
        body = entered.json()
        assert body["token"] is None  # nothing for a script of the page to keep
        cookie = entered.headers["set-cookie"]
        assert cookie.startswith("__Host-robobarista-worker=")
        for attribute in ("HttpOnly", "Secure", "Path=/", "SameSite=Strict"):
            assert attribute in cookie
        session = body["session"]["id"]
        assert browser.get(f"/api/v1/sessions/{session}").status_code == 200  # by cookie
        forged = browser.post(f"/api/v1/sessions/{session}/complete")
        assert forged.status_code == 403 and "X-CSRF-Token" in forged.text
        wrong = browser.post(
            f"/api/v1/sessions/{session}/complete", headers={"X-CSRF-Token": "x" * 43}
        )
        assert wrong.status_code == 403
        genuine = browser.post(
            f"/api/v1/sessions/{session}/complete", headers={"X-CSRF-Token": body["csrf_token"]}
        )
        assert genuine.status_code == 409 and "not submitted yet" in genuine.text
        framed = browser.post("/api/v1/sessions", json=mturk_entry())
        for attribute in ("HttpOnly", "Secure", "SameSite=None", "Partitioned"):
            assert attribute in framed.headers["set-cookie"]


def test_a_bearer_token_is_given_only_when_asked_for(
    client: TestClient, settings: Settings
) -> None:
    asked = client.post("/api/v1/sessions", params={"bearer": "true"}, json=invite_entry(settings))
    token = asked.json()["token"]
    assert token
    session = asked.json()["session"]["id"]
    headers = {"Authorization": f"Bearer {token}"}
    # a bearer request cannot come from another site's page: no CSRF token needed
    done = client.post(f"/api/v1/sessions/{session}/complete", headers=headers)
    assert done.status_code == 409 and "not submitted yet" in done.text
