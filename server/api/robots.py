"""The robots' side of authentication: an API key in ``X-API-Key``, and its rate limit.

API keys are separate from worker and admin tokens: a worker or admin token is not
a key, and a key is not a token. Each key may make ``predict_limits_per_key``
predictions (``server.ratelimit``, keyed on the key's id, in the deployment's
rate-limit storage), else 429 with ``Retry-After``.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, HTTPException, Request, status
from fastapi.security import APIKeyHeader

from server import models
from server.api.deps import SessionDep, SettingsDep
from server.ratelimit import enforce
from server.services import api_keys

api_key_header = APIKeyHeader(
    name="X-API-Key", auto_error=False, description="a robot's API key (owners create them)"
)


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
    if settings.predict_limits_per_key:
        enforce(
            request,
            scope="predictions per API key",
            key=str(row.id),
            limit=settings.predict_limits_per_key,
        )
    return row


#: The robot calling, by its API key.
RobotKey = Annotated[models.ApiKey, Depends(get_robot)]
