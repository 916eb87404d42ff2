"""The one rule for names people choose: admin user names, API key names, object names.

Each kind of name is the ``re.fullmatch`` of a pattern (never ``match`` with ``$``,
which admits a trailing newline), and none may be a reserved name:

    kind       pattern (fullmatch)                        e.g.
    admin      [A-Za-z0-9_.@-]{1,100}                     maria.lopez, lab-owner
    api_key    1-100 of [word chars, ' ', '.', ':', '@', '-'], arm 2, ur5:kitchen
               starting and ending with a visible one
    object     [A-Za-z0-9][A-Za-z0-9_.-]{0,99}            obj200, espresso-2

Reserved (every kind): '.' and '..'; names that end in '.' or ' ' (Windows drops
them, so two names would share one folder); the Windows device names CON, PRN, AUX,
NUL, COM1-COM9, LPT1-LPT9 in any case, alone or before an extension (``con.txt``).
Objects, whose names become folders of the export, also may not hold '..'.

Admin and object names are unique regardless of case (``ADMIN`` beside ``admin`` is refused):
:func:`name_key` (``server.models``, where the unique columns ``admins.username_key``
and ``objects.name_key`` are filled with it) is the form uniqueness is decided on.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

from server.errors import FieldError, InvalidInputError
from server.models import name_key

__all__ = ["RULES", "NameKind", "check_name", "name_key", "name_problem", "reserved_problem"]

NameKind = Literal["admin", "api_key", "object"]
MAX_NAME_LENGTH = 100

#: Windows device names: no file or folder may be called so (nor ``NAME.ext``).
WINDOWS_DEVICE_NAMES = frozenset(
    {"CON", "PRN", "AUX", "NUL"}
    | {f"COM{i}" for i in range(1, 10)}
    | {f"LPT{i}" for i in range(1, 10)}
)


@dataclass(frozen=True)
class NameRule:
    """A kind of name: its pattern (matched whole) and what the pattern says, in words."""

    pattern: re.Pattern[str]
    says: str
    example: str
    #: What a name of this kind is, in the refusal: "a valid name", "a plain folder name".
    noun: str = "a valid name"


RULES: dict[NameKind, NameRule] = {
    "admin": NameRule(
        re.compile(r"[A-Za-z0-9_.@\-]{1,100}"),
        "1-100 letters, digits, '_', '.', '@' or '-'",
        "maria.lopez",
    ),
    "api_key": NameRule(
        re.compile(r"[\w.:@\-](?:[\w .:@\-]{0,98}[\w.:@\-])?"),
        "1-100 letters, digits, spaces, '_', '.', ':', '@' or '-', "
        "starting and ending with a visible character",
        "arm 2",
    ),
    "object": NameRule(
        re.compile(r"[A-Za-z0-9][A-Za-z0-9_.\-]{0,99}"),
        "1-100 letters, digits, '_', '.' or '-', starting with a letter or digit",
        "obj200",
        "a plain folder name",
    ),
}


def reserved_problem(value: str) -> str | None:
    """Why ``value`` is a reserved name (of any kind), or None."""
    if value in (".", ".."):
        return f"{value!r} is reserved"
    if value.endswith((".", " ")):
        return f"{value!r} ends with {value[-1]!r}, which Windows drops from file names"
    device = value.split(".", 1)[0].rstrip(" ").upper()
    if device in WINDOWS_DEVICE_NAMES:
        return f"{value!r} is {device}, a device name reserved on Windows: no file may have it"
    return None


def name_problem(kind: NameKind, value: str) -> str | None:
    """Why ``value`` cannot be a name of ``kind``, or None (see the module's docstring)."""
    rule = RULES[kind]
    if not rule.pattern.fullmatch(value):
        return f"{value!r} is not {rule.noun}: {rule.says} (e.g. {rule.example})"
    if kind == "object" and ".." in value:
        return f"{value!r} holds '..'; a folder name may not"
    return reserved_problem(value)


def check_name(kind: NameKind, value: str, *, loc: tuple[str | int, ...] = ("name",)) -> None:
    """Raise :class:`InvalidInputError` (422, at ``loc``) unless ``value`` is a valid
    name of ``kind``."""
    problem = name_problem(kind, value)
    if problem is not None:
        raise InvalidInputError([FieldError(loc, problem)])
