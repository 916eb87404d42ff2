"""Responses shared by routes: the scene as compressed binary PLY."""

from __future__ import annotations

from typing import Any

from fastapi import Response

#: The OpenAPI description of a scene PLY answer.
PLY_RESPONSES: dict[int | str, dict[str, Any]] = {
    200: {
        "content": {"application/octet-stream": {}},
        "description": "binary little-endian PLY, Content-Encoding: gzip",
    }
}


def ply_response(gzipped: bytes) -> Response:
    """A gzip-compressed PLY, decompressed by the browser (three.js ``PLYLoader`` reads it)."""
    return Response(
        content=gzipped,
        media_type="application/octet-stream",
        headers={"Content-Encoding": "gzip", "Cache-Control": "private, max-age=3600"},
    )
