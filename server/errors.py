"""The exception hierarchy of the server's services, written down in one place.

Services raise these; ``server.main`` turns each into one HTTP status, so routes
stay short and no domain error becomes a 500::

    ServiceError              400  the request cannot be carried out as asked
    ├── NotFoundError         404  no such scene, assignment, session...
    ├── ForbiddenError        403  the caller may not touch this resource
    │   └── QuotaExceededError 403  an admin's stored scenes are at their quota
    ├── ConflictError         409  the resource is not in a state that allows this
    ├── RateLimitedError      429  too many requests of one kind; ``retry_after_s``
    ├── InvalidInputError      422  the body is well-formed JSON but its values are wrong;
    │                              ``errors`` name the field (e.g. waypoint 3, rotation)
    ├── TooLargeError          413  an upload over its limit (the limit is in the message)
    └── ImportRejectedError        400  a dataset cannot be imported (names the object/file)
"""

from __future__ import annotations

from dataclasses import dataclass


class ServiceError(Exception):
    status_code = 400

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class NotFoundError(ServiceError):
    status_code = 404


class ForbiddenError(ServiceError):
    status_code = 403


class QuotaExceededError(ForbiddenError):
    """An upload past the uploader's quota (the message names it and the way out)."""


class ConflictError(ServiceError):
    status_code = 409


class RateLimitedError(ServiceError):
    status_code = 429

    def __init__(self, message: str, retry_after_s: int) -> None:
        super().__init__(message)
        self.retry_after_s = max(1, retry_after_s)


class ImportRejectedError(ServiceError):
    status_code = 400


class TooLargeError(ServiceError):
    status_code = 413


@dataclass(frozen=True)
class FieldError:
    """One wrong value: ``loc`` such as ("waypoints", 3, "rotation"), and why."""

    loc: tuple[str | int, ...]
    msg: str


class InvalidInputError(ServiceError):
    status_code = 422

    def __init__(self, errors: list[FieldError]) -> None:
        self.errors = errors
        super().__init__("; ".join(f"{'.'.join(map(str, e.loc))}: {e.msg}" for e in errors))
