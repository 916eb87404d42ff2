"""The built editor is served at ``/``; the API keeps precedence; no build → a 503 that says why."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from fastapi.testclient import TestClient

from server.config import Settings
from server.main import create_app


@contextmanager
def _client(settings: Settings, webapp_dir: Path) -> Iterator[TestClient]:
    app = create_app(settings.model_copy(update={"webapp_dir": webapp_dir}))
    try:
        with TestClient(app) as client:
            yield client
    finally:
        app.state.engine.dispose()


def test_webapp_index_and_assets_are_served(settings: Settings, tmp_path: Path) -> None:
    dist = tmp_path / "dist"
    (dist / "assets").mkdir(parents=True)
    (dist / "index.html").write_text("<!doctype html><title>editor</title>")
    (dist / "assets" / "app.js").write_text("console.log('editor')")
    with _client(settings, dist) as client:
        index = client.get("/", params={"invite": "abc"})
        assert index.status_code == 200
        assert "<title>editor</title>" in index.text
        assert client.get("/assets/app.js").text == "console.log('editor')"
        assert client.get("/assets/missing.js").status_code == 404
        bundle = "console.log('a large bundle');\n" * 200
        (dist / "assets" / "bundle.js").write_text(bundle)
        gzipped = client.get("/assets/bundle.js", headers={"Accept-Encoding": "gzip"})
        assert gzipped.headers["content-encoding"] == "gzip"
        assert gzipped.text == bundle  # the client decompresses
        assert int(gzipped.headers["content-length"]) < len(bundle) / 10
        assert client.get("/api/v1/utils/health").json() == {"message": "ok"}
        assert client.get("/api/v1/openapi.json").status_code == 200


def test_webapp_refuses_path_traversal(settings: Settings, tmp_path: Path) -> None:
    dist = tmp_path / "dist"
    dist.mkdir()
    (dist / "index.html").write_text("<!doctype html>")
    (tmp_path / "secret.txt").write_text("secret")
    with _client(settings, dist) as client:
        for path in ("/../secret.txt", "/%2e%2e/secret.txt", "/assets/..%2f..%2fsecret.txt"):
            response = client.get(path)
            assert response.status_code == 404, path
            assert "secret" not in response.text


def test_unbuilt_webapp_says_how_to_build_it(settings: Settings, tmp_path: Path) -> None:
    with _client(settings, tmp_path / "no-build") as client:
        response = client.get("/")
        assert response.status_code == 503
        assert "./scripts/start" in response.text
        assert client.get("/api/v1/utils/health").status_code == 200


def test_admin_dashboard_is_served_at_admin(settings: Settings, tmp_path: Path) -> None:
    """The second page of the build (webapp/admin/index.html) at ``/admin/``; ``/admin``
    redirects there; the API's ``/api/v1/admin/...`` is untouched."""
    dist = tmp_path / "dist"
    (dist / "admin").mkdir(parents=True)
    (dist / "index.html").write_text("<!doctype html><title>editor</title>")
    (dist / "admin" / "index.html").write_text("<!doctype html><title>admin</title>")
    with _client(settings, dist) as client:
        page = client.get("/admin/")
        assert page.status_code == 200 and "<title>admin</title>" in page.text
        redirect = client.get("/admin", follow_redirects=False)
        assert redirect.status_code in (301, 307) and redirect.headers["location"].endswith(
            "/admin/"
        )
        assert client.get("/api/v1/admin/me").status_code == 401
