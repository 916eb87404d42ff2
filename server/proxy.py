"""Who is asking: the client's address and whether it came over TLS.

The TCP peer is the client, unless the peer is one of ``settings.trusted_proxies`` and
``settings.forwarded_header`` is set: then the header names the client. A header is
never believed from anyone else, so a client cannot choose the address its requests
are counted under (uvicorn's own proxy-header handling is turned off in ``serve``).
"""

from __future__ import annotations

import ipaddress

from starlette.types import Scope

from server.config import Settings

Network = ipaddress.IPv4Network | ipaddress.IPv6Network


def _address(text: str) -> ipaddress.IPv4Address | ipaddress.IPv6Address | None:
    try:
        return ipaddress.ip_address(text.strip().strip("[]"))
    except ValueError:
        return None


class TrustedProxy:
    """The settings' proxy rules, parsed once."""

    def __init__(self, settings: Settings) -> None:
        header = settings.forwarded_header
        self.header = header.lower().encode("latin-1") if header else None
        self.networks: list[Network] = [
            ipaddress.ip_network(p, strict=False) for p in settings.trusted_proxies
        ]

    def trusts(self, host: str) -> bool:
        address = _address(host)
        return address is not None and any(address in n for n in self.networks)

    def _header_values(self, scope: Scope, name: bytes) -> list[str]:
        lines = [v.decode("latin-1") for k, v in scope.get("headers", []) if k == name]
        return [part.strip() for part in ",".join(lines).split(",") if part.strip()]

    def _believed(self, scope: Scope) -> bool:
        return self.header is not None and self.trusts(_peer(scope))

    def client_address(self, scope: Scope) -> str:
        """The client's address: the rightmost untrusted address of the forwarded chain
        when a trusted proxy sent one, else the TCP peer."""
        peer = _peer(scope)
        if not self._believed(scope):
            return peer
        assert self.header is not None
        chain = self._header_values(scope, self.header)
        for hop in reversed(chain):
            if not self.trusts(hop):
                address = _address(hop)
                return str(address) if address is not None else hop[:64]
        return chain[0][:64] if chain else peer

    def came_over_tls(self, scope: Scope) -> bool:
        if scope.get("scheme") in ("https", "wss"):
            return True
        if not self._believed(scope):
            return False
        proto = self._header_values(scope, b"x-forwarded-proto")
        return bool(proto) and proto[-1].lower() == "https"


def _peer(scope: Scope) -> str:
    client = scope.get("client")
    return str(client[0]) if client else "unknown"
