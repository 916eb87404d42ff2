"""Signed tokens (itsdangerous) for workers, admins and invite links; Argon2 passwords.

Each kind of token has its own salt, so a worker token is never an admin token.
"""

from __future__ import annotations

from argon2 import PasswordHasher
from argon2.exceptions import InvalidHashError, VerificationError
from itsdangerous import BadData, URLSafeTimedSerializer

from server.config import Settings

_hasher = PasswordHasher()


def _serializer(settings: Settings, salt: str) -> URLSafeTimedSerializer:
    return URLSafeTimedSerializer(settings.secret_key.get_secret_value(), salt=salt)


def make_worker_token(*, settings: Settings, worker_id: int) -> str:
    return _serializer(settings, "worker").dumps({"w": worker_id})


def read_worker_token(*, settings: Settings, token: str) -> int | None:
    """The worker id of a valid, unexpired token; None otherwise."""
    return _read(settings, "worker", token, "w", settings.worker_token_max_age_s)


def make_admin_token(*, settings: Settings, admin_id: int) -> str:
    return _serializer(settings, "admin").dumps({"a": admin_id})


def read_admin_token(*, settings: Settings, token: str) -> int | None:
    return _read(settings, "admin", token, "a", settings.admin_token_max_age_s)


def make_invite(*, settings: Settings, study: str) -> str:
    """The code of a plain invite link (``?invite=CODE``) for ``study``; it never expires."""
    return _serializer(settings, "invite").dumps({"s": study})


def read_invite(*, settings: Settings, code: str) -> str | None:
    try:
        data = _serializer(settings, "invite").loads(code)
    except BadData:
        return None
    study = data.get("s") if isinstance(data, dict) else None
    return study if isinstance(study, str) else None


def _read(settings: Settings, salt: str, token: str, key: str, max_age: int) -> int | None:
    try:
        data = _serializer(settings, salt).loads(token, max_age=max_age)
    except BadData:
        return None
    value = data.get(key) if isinstance(data, dict) else None
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def hash_password(password: str) -> str:
    return _hasher.hash(password)


def verify_password(password: str, password_hash: str) -> bool:
    try:
        return _hasher.verify(password_hash, password)
    except (VerificationError, InvalidHashError):
        return False
