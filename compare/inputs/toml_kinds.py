"""The kinds of TOML values the project's files take, and the check of a table's keys against
them: shared by scenario files, sweep files and robot files."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

from ddxval.errors import ParameterError

Kind = tuple[str, Callable[[object], bool]]
"""A TOML value kind: its description for error messages and a test."""


def is_number(value: object) -> bool:
    """A finite int or float (TOML's nan and inf are refused where the user wrote them)."""
    return (
        isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    )


NUMBER: Kind = ("a finite number", is_number)
INTEGER: Kind = ("an integer", lambda v: isinstance(v, int) and not isinstance(v, bool))
STRING: Kind = ("a string", lambda v: isinstance(v, str))
BOOLEAN: Kind = ("true or false", lambda v: isinstance(v, bool))
TABLE: Kind = ("a table", lambda v: isinstance(v, dict))
NUMBERS: Kind = (
    "an array of finite numbers",
    lambda v: isinstance(v, list) and all(is_number(x) for x in v),
)
STRINGS: Kind = (
    "an array of strings",
    lambda v: isinstance(v, list) and all(isinstance(x, str) for x in v),
)


def check_keys(
    where: str,
    section: str,
    table: Mapping[str, object],
    kinds: Mapping[str, Kind],
    required: tuple[str, ...] = (),
) -> None:
    """Unknown keys, missing required keys and values of the wrong kind raise ParameterError."""
    prefix = f"{section}." if section else ""
    allowed = ", ".join(kinds)
    for key, value in table.items():
        if key not in kinds:
            raise ParameterError(f"{prefix}{key}", value, f"a known key: {allowed}", where)
        description, is_kind = kinds[key]
        if not is_kind(value):
            raise ParameterError(f"{prefix}{key}", value, description, where)
    for key in required:
        if key not in table:
            raise ParameterError(f"{prefix}{key}", None, f"{kinds[key][0]} (required key)", where)
