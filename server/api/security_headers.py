"""Security headers on every response: CSP, nosniff, Referrer-Policy, HSTS over TLS.

The Content-Security-Policy lets scripts and styles come from the app itself only (no
inline script or style, no eval), connections go to the app only, and the editor be
framed only by itself and the marketplaces' worker sites (``settings.frame_ancestors``:
an MTurk ExternalQuestion is an iframe); the admin dashboard and the API docs, where
admins sign in and paste tokens, may be framed by no site (``frame-ancestors 'none'``
and ``X-Frame-Options: DENY``: clickjacking); forms may post to the MTurk submit hosts
(the ``externalSubmit`` form). Images may be ``data:`` (icons inlined by the build and by
Swagger UI). HSTS goes out only on requests that came over TLS, directly or per the
trusted proxy (``server.proxy``): a plain-HTTP development server must not pin a
browser to HTTPS.
"""

from __future__ import annotations

from starlette.datastructures import MutableHeaders
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from server.config import Settings
from server.proxy import TrustedProxy

#: Pages that no other site may frame: the admin dashboard and the API docs.
UNFRAMED_PREFIXES = ("/admin", "/docs")


def unframed(path: str) -> bool:
    return any(path == p or path.startswith(f"{p}/") for p in UNFRAMED_PREFIXES)


def content_security_policy(settings: Settings, *, framed: bool = True) -> str:
    """The CSP; ``framed``: the marketplaces' sites may frame it (else no site may)."""
    ancestors = " ".join(["'self'", *settings.frame_ancestors]) if framed else "'none'"
    forms = " ".join(["'self'", *(h.rstrip("/") for h in settings.mturk_submit_hosts)])
    return "; ".join(
        [
            "default-src 'self'",
            "script-src 'self'",
            "style-src 'self'",
            "img-src 'self' data: blob:",
            "font-src 'self' data:",
            "connect-src 'self'",
            "worker-src 'self' blob:",
            "object-src 'none'",
            "base-uri 'none'",
            f"form-action {forms}",
            f"frame-ancestors {ancestors}",
        ]
    )


class SecurityHeaders:
    """Adds the headers to each HTTP response that does not set them itself."""

    def __init__(self, app: ASGIApp, settings: Settings, proxy: TrustedProxy) -> None:
        self.app = app
        self.proxy = proxy
        self.headers = {
            "Content-Security-Policy": content_security_policy(settings),
            "X-Content-Type-Options": "nosniff",
            "Referrer-Policy": "no-referrer",
            "Cross-Origin-Resource-Policy": "same-origin",
        }
        self.unframed_headers = {
            **self.headers,
            "Content-Security-Policy": content_security_policy(settings, framed=False),
            "X-Frame-Options": "DENY",
        }
        self.hsts = (
            f"max-age={settings.hsts_max_age_s}; includeSubDomains"
            if settings.hsts_max_age_s
            else None
        )

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        tls = self.hsts is not None and self.proxy.came_over_tls(scope)
        own = self.unframed_headers if unframed(scope.get("path", "")) else self.headers

        async def with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = MutableHeaders(scope=message)
                for name, value in own.items():
                    headers.setdefault(name, value)
                if tls:
                    assert self.hsts is not None
                    headers.setdefault("Strict-Transport-Security", self.hsts)
            await send(message)

        await self.app(scope, receive, with_headers)
