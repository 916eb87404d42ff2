"""An admin's sign-in, refresh and sign-out.

Guessing is limited by OWASP's *device cookies* ("Slow Down Online Guessing Attacks
with Device Cookies", linked from its Authentication Cheat Sheet): a browser that
signed in as an account holds a signed cookie naming it; its later attempts at that
account count only against the cookie's own failures (``login_limits_per_device``).
A browser without one (an untrusted device) meets the limits per address
(``login_limits_per_address``), per (address, account) pair
(``login_limits_per_address_account``) and per account over every untrusted device
(``login_limits_per_account``). So an attacker without the cookie stays limited, and
his failures never lock out the owner's browser that has it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from fastapi import APIRouter, Depends, HTTPException, Request, Response, status

from server import models, schemas
from server.api.cookies import set_session_cookie
from server.api.deps import SessionDep, SettingsDep, SignedInAdmin
from server.api.responses import NO_STORE, no_store
from server.config import Settings
from server.ratelimit import Limiter, client_address, enforce, limiter_of, parse_limit, refusal
from server.security import make_admin_token, make_device_cookie, read_device_cookie
from server.services import admins, audit
from server.services.names import name_key

router = APIRouter(prefix="/admin", tags=["admin"])

#: The device cookie of a browser that signed in (HttpOnly, Secure, SameSite=Strict).
DEVICE_COOKIE = "__Host-robobarista-admin-device"
#: Audit actions of sign-ins.
LOGIN, LOGIN_FAILED = "login.succeeded", "login.failed"
#: Scopes of the failure counters (``server.ratelimit``).
_PAIR, _ACCOUNT, _DEVICE = (
    "admin login failures (address, account)",
    "admin login failures (untrusted devices)",
    "admin login failures (device)",
)


def _token(settings: Settings, admin: models.Admin, signed_in_at: int | None) -> schemas.Token:
    token = make_admin_token(
        settings=settings, admin_id=admin.id, version=admin.token_version, signed_in_at=signed_in_at
    )
    return schemas.Token(access_token=token, expires_in=settings.admin_token_max_age_s)


@dataclass(frozen=True)
class _Failures:
    """One counter of failed sign-ins: its scope, key and limit, and what it counts."""

    scope: str
    key: str
    limit: str
    what: str

    def admit(self, limiter: Limiter) -> None:
        wait = limiter.check(self.scope, self.key, parse_limit(self.limit))
        if wait is not None:
            raise refusal(f"failed logins of this {self.what}", self.limit, wait)

    def hit(self, limiter: Limiter) -> None:
        limiter.hit(self.scope, self.key, parse_limit(self.limit))

    def clear(self, limiter: Limiter) -> None:
        limiter.clear(self.scope, self.key, parse_limit(self.limit))


@router.post("/login", dependencies=[Depends(no_store)])
def login(
    body: schemas.AdminLogin,
    request: Request,
    response: Response,
    db: SessionDep,
    settings: SettingsDep,
) -> schemas.Token:
    """An admin token (valid ``expires_in`` seconds; refresh it with ``/admin/refresh``)
    and the browser's device cookie. Attempts are limited (429 with Retry-After) as
    ``server/README.md`` says: a browser that signed in as this account before is not
    held back by others' failures."""
    account, address = name_key(body.username), client_address(request)
    limiter = limiter_of(request)
    nonce = read_device_cookie(
        settings=settings, cookie=request.cookies.get(DEVICE_COOKIE), username_key=account
    )
    device = (
        None
        if nonce is None
        else _Failures(_DEVICE, nonce, settings.login_limits_per_device, "device")
    )
    untrusted = [
        _Failures(
            _PAIR, f"{address} {account}", settings.login_limits_per_address_account, "address"
        ),
        _Failures(_ACCOUNT, account, settings.login_limits_per_account, "account from new devices"),
    ]
    if device is not None and limiter.check(device.scope, device.key, parse_limit(device.limit)):
        device = None  # over its own failures: an untrusted device again
    if device is None:
        enforce(request, scope="admin logins", key=address, limit=settings.login_limits_per_address)
        for counter in untrusted:
            counter.admit(limiter)
    admin = admins.authenticate(db=db, username=body.username, password=body.password)
    seen = {"username": body.username, "address": address, "known_device": device is not None}
    if admin is None:
        for counter in [device] if device is not None else untrusted:
            counter.hit(limiter)
        audit.record_now(
            db=db,
            admin=None,
            actor=audit.ANONYMOUS,
            action=LOGIN_FAILED,
            target="admin",
            after=seen,
        )
        raise HTTPException(
            status_code=status.HTTP_401_UNAUTHORIZED, detail="wrong credentials", headers=NO_STORE
        )
    (device or untrusted[0]).clear(limiter)  # the account's count of others' failures stays
    set_session_cookie(
        response,
        name=DEVICE_COOKIE,
        value=make_device_cookie(settings=settings, username_key=account),
        max_age_s=settings.admin_device_cookie_max_age_days * 24 * 3600,
        cross_site=False,
    )
    audit.record_now(db=db, admin=admin, action=LOGIN, target=f"admin:{admin.id}", after=seen)
    return _token(settings, admin, None)


@router.post("/refresh", dependencies=[Depends(no_store)])
def refresh(signed_in: SignedInAdmin, settings: SettingsDep) -> schemas.Token:
    """A fresh token for the same sign-in (the dashboard calls it before its token
    expires); 401 once ``admin_session_max_age_s`` has passed since the sign-in."""
    credential = signed_in.credential
    if time.time() - credential.signed_in_at >= settings.admin_session_max_age_s:
        raise HTTPException(
            status_code=status.HTTP_401_UNAUTHORIZED,
            detail=f"signed in over {settings.admin_session_max_age_s} s ago; sign in again",
            headers={"WWW-Authenticate": "Bearer", **NO_STORE},
        )
    return _token(settings, signed_in.admin, credential.signed_in_at)


@router.post("/logout", status_code=status.HTTP_204_NO_CONTENT)
def logout(signed_in: SignedInAdmin, db: SessionDep) -> None:
    """Sign out: every token of this account stops working at once, on every device."""
    admins.sign_out(db=db, admin=signed_in.admin)
