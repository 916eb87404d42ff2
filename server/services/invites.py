"""Invite links: plain (anyone with the link, one anonymous worker per browser) and
personal (one code per participant: the code is what the participant holds, so the
participant cannot be chosen in the URL). Every code expires."""

from __future__ import annotations

import datetime as dt
import re
from dataclasses import dataclass
from urllib.parse import urlencode

from server.config import Settings
from server.errors import FieldError, InvalidInputError
from server.security import make_invite

#: A study or participant name: what an entry's ids may hold (see ``schemas.ExternalId``).
NAME = re.compile(r"^[A-Za-z0-9_.:\-]{1,100}$")


@dataclass(frozen=True)
class IssuedInvite:
    code: str
    study: str
    participant: str | None
    expires_at: dt.datetime

    @property
    def link(self) -> str:
        """The entry link's path and query (put the platform's address before it)."""
        return f"/?{urlencode({'invite': self.code})}"


def issue_invite(
    *,
    settings: Settings,
    study: str,
    participant: str | None = None,
    expires_in_days: float | None = None,
    link: str | None = None,
) -> IssuedInvite:
    """A signed invite code for ``study`` (personal when ``participant`` is given)."""
    errors = [
        FieldError((field,), "1-100 letters, digits, '_', '.', ':' or '-'")
        for field, value in (("study", study), ("participant", participant))
        if value is not None and not NAME.match(value)
    ]
    days = settings.invite_expiry_days if expires_in_days is None else expires_in_days
    if not 0 < days <= 3650:
        errors.append(FieldError(("expires_in_days",), f"must be in (0, 3650], not {days}"))
    if errors:
        raise InvalidInputError(errors)
    now = dt.datetime.now(dt.UTC).replace(microsecond=0)
    expires_at = now + dt.timedelta(seconds=round(days * 86400))
    code = make_invite(
        settings=settings, study=study, participant=participant, expires_at=expires_at, link=link
    )
    return IssuedInvite(code, study, participant, expires_at)
