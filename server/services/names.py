"""The one rule for names that people choose: objects (and, to be reconciled, admins and
API keys).

An object's name is its folder in the export zip and on whoever unpacks it (Windows
included), so it must be a plain, portable folder name::

    [A-Za-z0-9][A-Za-z0-9_.-]{0,99}     matched whole (re.fullmatch: no trailing newline)

and not ``..`` anywhere, not ending in ``.``, and not a name Windows reserves for a
device (``CON``, ``PRN``, ``AUX``, ``NUL``, ``COM1``-``COM9``, ``LPT1``-``LPT9``, in any
case, with or without an extension: ``con.txt`` is the console too). Uniqueness ignores
case (``Obj1`` and ``obj1`` would be one folder on a case-insensitive file system); the
database holds it (``objects.name_key``).
"""

from __future__ import annotations

import re

from server.errors import FieldError, InvalidInputError
from server.models import name_key

__all__ = ["MAX_NAME", "NAME_PATTERN", "RESERVED_NAMES", "check_name", "name_key", "name_problem"]

#: The longest name (the ``String(100)`` columns).
MAX_NAME = 100
#: A plain folder name, matched whole.
NAME_PATTERN = re.compile(rf"[A-Za-z0-9][A-Za-z0-9_.\-]{{0,{MAX_NAME - 1}}}")
#: Device names Windows reserves, with or without an extension (compared in upper case).
RESERVED_NAMES = frozenset(
    {
        "CON",
        "PRN",
        "AUX",
        "NUL",
        *(f"COM{i}" for i in range(1, 10)),
        *(f"LPT{i}" for i in range(1, 10)),
    }
)


def name_problem(value: str) -> str | None:
    """Why ``value`` is not an acceptable name, or None."""
    if not NAME_PATTERN.fullmatch(value):
        return (
            f"{value!r} is not a plain folder name: 1-{MAX_NAME} letters, digits, '_', '.' "
            "or '-', starting with a letter or digit (e.g. obj200)"
        )
    if ".." in value or value.endswith("."):
        return f"{value!r} holds '..' or ends with '.'; choose a plain folder name (e.g. obj200)"
    if value.split(".", 1)[0].upper() in RESERVED_NAMES:
        return (
            f"{value!r} is a device name reserved on Windows (CON, PRN, AUX, NUL, COM1-9, LPT1-9)"
        )
    return None


def check_name(kind: str, value: str) -> None:
    """Refuse a bad ``kind`` name (``"object"``...) with a 422 naming the field ``kind``."""
    problem = name_problem(value)
    if problem is not None:
        raise InvalidInputError([FieldError(("body", kind), problem)])
