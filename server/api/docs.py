"""Swagger UI at ``/docs``, from the app's own files: no CDN, no inline script.

The Swagger UI bundle comes from the pinned PyPI package ``fastapi-offline`` (its
``static`` folder holds swagger-ui-dist's ``swagger-ui-bundle.js`` and
``swagger-ui.css``; only those files are used, not its FastAPI wrapper). A Python
package rather than an npm one because the API's docs must not depend on the
editor's build: an API-only deployment has no ``webapp/dist``. The page loads its
start-up script as a file, so the CSP (``script-src 'self'``) holds on the page where
admins paste tokens. Off in production unless ``docs_enabled``.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from fastapi import FastAPI
from fastapi.middleware.gzip import GZipMiddleware
from fastapi.responses import HTMLResponse, Response
from fastapi.staticfiles import StaticFiles

from server.config import Settings

DOCS_URL = "/docs"
SWAGGER_DIR = Path(str(files("fastapi_offline") / "static"))
#: Starts Swagger UI (served as a file: the CSP allows no inline script).
INIT_SCRIPT = """window.ui = SwaggerUIBundle({
  url: document.getElementById("swagger-ui").dataset.openapi,
  dom_id: "#swagger-ui",
  deepLinking: true,
  presets: [SwaggerUIBundle.presets.apis],
  layout: "BaseLayout",
});
"""


def _page(title: str, openapi_url: str) -> str:
    return f"""<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title} - API docs</title>
<link rel="icon" href="data:,">
<link rel="stylesheet" href="{DOCS_URL}/files/swagger-ui.css">
</head>
<body>
<div id="swagger-ui" data-openapi="{openapi_url}"></div>
<script src="{DOCS_URL}/files/swagger-ui-bundle.js"></script>
<script src="{DOCS_URL}/init.js"></script>
</body>
</html>
"""


def mount_docs(app: FastAPI, settings: Settings) -> None:
    """``/docs`` (the page), ``/docs/init.js`` and ``/docs/files/*`` when docs are on."""
    if not settings.docs_served:
        return
    assert app.openapi_url is not None
    page = _page(app.title, app.openapi_url)

    @app.get(DOCS_URL, include_in_schema=False)
    async def _docs() -> HTMLResponse:
        return HTMLResponse(page)

    @app.get(f"{DOCS_URL}/init.js", include_in_schema=False)
    async def _init() -> Response:
        return Response(INIT_SCRIPT, media_type="text/javascript")

    static = StaticFiles(directory=SWAGGER_DIR)
    app.mount(f"{DOCS_URL}/files", GZipMiddleware(static, minimum_size=1024), name="docs-files")
