"""Session cookies and CSRF protection for the requests they authenticate.

A browser holds its session in an HttpOnly, Secure cookie (``__Host-`` prefixed: no
Domain, Path /, only over TLS or on localhost), so no script of the page can read the
credential. Requests that change state and are authenticated by a cookie must also
carry ``X-CSRF-Token``: an HMAC of the session's stable id that the app's own page
receives in a JSON answer; another site can make the browser send the cookie but can
neither read nor compute the token. Requests with ``Authorization: Bearer`` need no
CSRF token: a browser never adds that header cross-site by itself, and a page of
another origin cannot set it without a CORS preflight that the app does not grant.

``set_session_cookie`` and ``require_csrf`` take the cookie's name, so that the admin
dashboard's session can use the same mechanism as the worker's.
"""

from __future__ import annotations

import re

from fastapi import HTTPException, Request, Response, status

from server.config import Settings
from server.security import csrf_matches

WORKER_COOKIE = "__Host-robobarista-worker"
CSRF_HEADER = "X-CSRF-Token"
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
COOKIE_SAFE = re.compile(r"^[A-Za-z0-9_.\-]+$")


def set_session_cookie(
    response: Response, *, name: str, value: str, max_age_s: int, cross_site: bool
) -> None:
    """HttpOnly and Secure always. ``cross_site``: the page runs in another site's frame
    (an MTurk ExternalQuestion): ``SameSite=None; Partitioned`` (CHIPS), a cookie that
    browsers keep for that embedding site only and allow where third-party cookies are
    blocked. Else ``SameSite=Strict``.

    Written by hand: Python's http.cookies knows ``Partitioned`` only from 3.14 on.
    ``value`` must be cookie-safe (a signed token: letters, digits, ``-_.``).
    """
    if not COOKIE_SAFE.match(value) or not COOKIE_SAFE.match(name):
        raise ValueError("a session cookie's name and value are URL-safe tokens")
    attributes = [f"{name}={value}", f"Max-Age={max_age_s}", "Path=/", "Secure", "HttpOnly"]
    attributes += ["SameSite=None", "Partitioned"] if cross_site else ["SameSite=Strict"]
    response.headers.append("set-cookie", "; ".join(attributes))


def require_csrf(request: Request, *, settings: Settings, session_id: str) -> None:
    """403 unless a state-changing request carries the CSRF token of ``session_id``."""
    if request.method in SAFE_METHODS:
        return
    token = request.headers.get(CSRF_HEADER)
    if not csrf_matches(settings=settings, session_id=session_id, token=token):
        raise HTTPException(
            status_code=status.HTTP_403_FORBIDDEN,
            detail=f"missing or wrong {CSRF_HEADER} header (required with the session cookie)",
        )
