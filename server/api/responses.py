"""Responses shared by routes: the scene as compressed binary PLY; a retry's status;
no caching of credentials."""

from __future__ import annotations

from typing import Any

from fastapi import Response, status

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


#: Answers that carry a credential (a token, a session cookie): no cache may keep them.
NO_STORE = {"Cache-Control": "no-store"}


def no_store(response: Response) -> None:
    """A dependency of such routes: ``dependencies=[Depends(no_store)]``."""
    response.headers.update(NO_STORE)


def answered_before(response: Response, *, created: bool) -> None:
    """A retry of a stored request answers 200 with the stored record (201 when new)."""
    if not created:
        response.status_code = status.HTTP_200_OK
