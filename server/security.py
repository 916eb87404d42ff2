"""Signed tokens (itsdangerous) for workers, admins, invite links and CSRF; Argon2 passwords.

Each kind of token has its own salt, so a worker token is never an admin token. All
are signed with ``Settings.signing_key()`` (never a key that ships in the code).
"""

from __future__ import annotations

import base64
import datetime as dt
import hashlib
import hmac
import secrets
import time
from dataclasses import dataclass

from argon2 import PasswordHasher
from argon2.exceptions import InvalidHashError, VerificationError
from itsdangerous import BadData, URLSafeTimedSerializer

from server.config import Settings

_hasher = PasswordHasher()
#: Verified when the account does not exist, so that a login takes as long for an
#: unknown name as for a known one (the name's existence does not leak by timing).
_DUMMY_HASH = _hasher.hash(secrets.token_urlsafe(16))


def _serializer(settings: Settings, salt: str) -> URLSafeTimedSerializer:
    return URLSafeTimedSerializer(settings.signing_key(), salt=salt)


# -- workers -------------------------------------------------------------------------------
@dataclass(frozen=True)
class WorkerCredential:
    """What a worker token says: the worker, and the browser it was issued to ("" for a
    token that no browser cookie carries)."""

    worker_id: int
    browser: str


def new_browser_id() -> str:
    """A browser's random id, carried in its worker cookie (128 bits)."""
    return secrets.token_urlsafe(16)


def browser_fingerprint(browser_id: str) -> str:
    """What the database keeps of a browser id: its SHA-256 (hex)."""
    return hashlib.sha256(browser_id.encode()).hexdigest()


def make_worker_token(*, settings: Settings, worker_id: int, browser: str = "") -> str:
    return _serializer(settings, "worker").dumps({"w": worker_id, "b": browser})


def read_worker_token(*, settings: Settings, token: str) -> WorkerCredential | None:
    """The credential of a valid, unexpired token; None otherwise."""
    data = _load(settings, "worker", token, settings.worker_token_max_age_s)
    worker_id = data.get("w") if data else None
    browser = data.get("b", "") if data else ""
    if not _is_id(worker_id) or not isinstance(browser, str):
        return None
    assert isinstance(worker_id, int)
    return WorkerCredential(worker_id, browser)


# -- admins --------------------------------------------------------------------------------
@dataclass(frozen=True)
class AdminCredential:
    """What an admin token says: the account, its ``token_version`` when the token was
    issued (a token of an older version is revoked), and when the sign-in began (Unix
    seconds: a refresh keeps it, so a session ends ``admin_session_max_age_s`` after it)."""

    admin_id: int
    version: int
    signed_in_at: int


def make_admin_token(
    *, settings: Settings, admin_id: int, version: int, signed_in_at: int | None = None
) -> str:
    """An admin's access token, valid ``admin_token_max_age_s``; ``signed_in_at`` (default
    now) carries over from the token a refresh replaces."""
    start = int(time.time()) if signed_in_at is None else signed_in_at
    return _serializer(settings, "admin").dumps({"a": admin_id, "v": version, "s": start})


def read_admin_token(*, settings: Settings, token: str) -> AdminCredential | None:
    """The credential of a genuine, unexpired token; None otherwise (tokens from before
    token versions, without one, included)."""
    data = _load(settings, "admin", token, settings.admin_token_max_age_s)
    admin_id, version, start = data.get("a"), data.get("v"), data.get("s")
    if not (_is_id(admin_id) and _is_id(version) and _is_id(start)):
        return None
    assert isinstance(admin_id, int) and isinstance(version, int) and isinstance(start, int)
    return AdminCredential(admin_id, version, start)


def make_device_cookie(*, settings: Settings, username_key: str) -> str:
    """A device cookie (OWASP's "device cookies" against online guessing): given to the
    browser that signed in as ``username_key``; it names the account and a random nonce
    (the browser's own failure counter)."""
    data = {"u": username_key, "n": secrets.token_urlsafe(12)}
    return _serializer(settings, "admin-device").dumps(data)


def read_device_cookie(*, settings: Settings, cookie: str | None, username_key: str) -> str | None:
    """The nonce of a genuine, unexpired device cookie of ``username_key``, else None."""
    if not cookie:
        return None
    max_age = settings.admin_device_cookie_max_age_days * 24 * 3600
    data = _load(settings, "admin-device", cookie, max_age)
    nonce = data.get("n")
    if data.get("u") != username_key or not isinstance(nonce, str):
        return None
    return nonce


# -- invite links --------------------------------------------------------------------------
@dataclass(frozen=True)
class Invite:
    """A decoded invite code: the study, the participant of a personal invite (None for
    a plain invite, open to anyone with the link) and when it stops working."""

    study: str
    participant: str | None
    expires_at: dt.datetime


def make_invite(
    *,
    settings: Settings,
    study: str,
    participant: str | None = None,
    expires_at: dt.datetime | None = None,
    link: str | None = None,
) -> str:
    """The code of an invite link (``?invite=CODE``) for ``study``: personal when it
    names a ``participant``; it stops working at ``expires_at`` (whole seconds; default:
    the settings' ``invite_expiry_days`` from now). ``link``: a study link's token, so that
    each link's code is its own (and can be revoked alone)."""
    if expires_at is None:
        expires_at = dt.datetime.now(dt.UTC) + dt.timedelta(days=settings.invite_expiry_days)
    data: dict[str, object] = {"s": study, "e": int(expires_at.timestamp())}
    if participant is not None:
        data["p"] = participant
    if link is not None:
        data["l"] = link
    return _serializer(settings, "invite").dumps(data)


def read_invite(*, settings: Settings, code: str) -> Invite | None:
    """The invite of a genuine code (expired or not); None for a forged or malformed one.

    Codes without an expiry (made before invites expired) are refused.
    """
    data = _load(settings, "invite", code, None)
    if not data:
        return None
    study, participant, expiry = data.get("s"), data.get("p"), data.get("e")
    if not isinstance(study, str) or not _is_id(expiry):
        return None
    if participant is not None and not isinstance(participant, str):
        return None
    assert isinstance(expiry, int)
    return Invite(study, participant, dt.datetime.fromtimestamp(expiry, dt.UTC))


# -- CSRF -----------------------------------------------------------------------------------
def csrf_token(*, settings: Settings, session_id: str) -> str:
    """The anti-CSRF token of a cookie session's stable id (HMAC-SHA256).

    A page of the app receives it in a JSON answer and sends it back in the
    ``X-CSRF-Token`` header; another site can neither read it nor compute it.
    """
    mac = hmac.new(settings.signing_key().encode(), b"csrf\x00" + session_id.encode(), "sha256")
    return base64.urlsafe_b64encode(mac.digest()).decode().rstrip("=")


def csrf_matches(*, settings: Settings, session_id: str, token: str | None) -> bool:
    if not token or not session_id:
        return False
    expected = csrf_token(settings=settings, session_id=session_id)
    return hmac.compare_digest(expected.encode(), token.encode())


# -- marketplaces --------------------------------------------------------------------------
def prolific_completion_code(*, settings: Settings, study: str) -> str:
    """The completion code of a Prolific study: the configured one, else the study's own
    (8 characters derived from the secret key; enter it in the study on Prolific)."""
    if settings.prolific_completion_code is not None:
        return settings.prolific_completion_code.get_secret_value().strip()
    mac = hmac.new(settings.signing_key().encode(), b"prolific\x00" + study.encode(), "sha256")
    return base64.b32encode(mac.digest()).decode()[:8]


# -- passwords ------------------------------------------------------------------------------
def hash_password(password: str) -> str:
    return _hasher.hash(password)


def verify_password(password: str, password_hash: str | None) -> bool:
    """Whether ``password`` matches; with no hash (no such account), the same work is
    done against a dummy hash and the answer is False."""
    try:
        return _hasher.verify(password_hash or _DUMMY_HASH, password) and password_hash is not None
    except (VerificationError, InvalidHashError):
        return False


# -- helpers ---------------------------------------------------------------------------------
def _load(settings: Settings, salt: str, token: str, max_age: int | None) -> dict[str, object]:
    try:
        data = _serializer(settings, salt).loads(token, max_age=max_age)
    except BadData:
        return {}
    return data if isinstance(data, dict) else {}


def _is_id(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)
