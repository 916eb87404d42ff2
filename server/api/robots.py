"""The robots' side of authentication: an API key in ``X-API-Key``, and its rate limit.

API keys are separate from worker and admin tokens: a worker or admin token is not
a key, and a key is not a token. Each key may make ``api_key_rate_limit_per_minute``
predictions in any sliding minute, per server process (a moving window of the
``limits`` library, in memory), else 429 with ``Retry-After``.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Annotated

from fastapi import Depends, HTTPException, Request, status
from fastapi.security import APIKeyHeader
from limits import RateLimitItemPerMinute
from limits.storage import MemoryStorage
from limits.strategies import MovingWindowRateLimiter

from server import models
from server.api.deps import SessionDep, SettingsDep
from server.services import api_keys

api_key_header = APIKeyHeader(
    name="X-API-Key", auto_error=False, description="a robot's API key (owners create them)"
)
_lock = threading.Lock()


class KeyRateLimit:
    """At most ``per_minute`` hits per key in any sliding minute (0: no limit)."""

    def __init__(self, per_minute: int) -> None:
        self.item = RateLimitItemPerMinute(per_minute) if per_minute else None
        self.limiter = MovingWindowRateLimiter(MemoryStorage())

    def retry_after(self, key_id: int) -> int | None:
        """None if this hit is allowed (and counted), else the seconds to wait."""
        if self.item is None or self.limiter.hit(self.item, "api-key", str(key_id)):
            return None
        reset = self.limiter.get_window_stats(self.item, "api-key", str(key_id)).reset_time
        return max(1, math.ceil(reset - time.time()))


def retry_after(request: Request, per_minute: int, key_id: int) -> int | None:
    """The rate limit of ``key_id`` in this app (one limiter per app, made on first use)."""
    with _lock:
        limit = getattr(request.app.state, "key_rate_limit", None)
        if limit is None:
            limit = request.app.state.key_rate_limit = KeyRateLimit(per_minute)
    return limit.retry_after(key_id)


def get_robot(
    request: Request,
    db: SessionDep,
    settings: SettingsDep,
    key: Annotated[str | None, Depends(api_key_header)],
) -> models.ApiKey:
    if not key:
        raise HTTPException(
            status_code=status.HTTP_401_UNAUTHORIZED,
            detail="missing API key: send it as the X-API-Key header (an owner creates keys "
            "with POST /api/v1/admin/api-keys or `robobarista api-key create NAME`)",
        )
    row = api_keys.authenticate(db=db, key=key)
    if row is None:
        raise HTTPException(
            status_code=status.HTTP_401_UNAUTHORIZED, detail="invalid or revoked API key"
        )
    wait = retry_after(request, settings.api_key_rate_limit_per_minute, row.id)
    if wait is not None:
        raise HTTPException(
            status_code=status.HTTP_429_TOO_MANY_REQUESTS,
            detail=f"too many predictions: at most {settings.api_key_rate_limit_per_minute} "
            "a minute per API key",
            headers={"Retry-After": str(wait)},
        )
    return row


#: The robot calling, by its API key.
RobotKey = Annotated[models.ApiKey, Depends(get_robot)]
