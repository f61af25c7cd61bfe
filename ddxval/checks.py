"""Checks of single values shared by the project's records: each raises ``ParameterError``
naming the field and what is allowed."""

from __future__ import annotations

import math

from ddxval.errors import ParameterError


def check_positive(where: str, name: str, value: object) -> None:
    """A finite real number > 0 (not a bool), else ParameterError naming the field."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(name, value, "a real number > 0", where)
    if not math.isfinite(value) or value <= 0:
        raise ParameterError(name, value, "a finite number > 0", where)


def check_one_of(where: str, name: str, value: object, allowed: tuple[str, ...]) -> None:
    """``value`` is one of ``allowed``, else ParameterError listing them."""
    if value not in allowed:
        raise ParameterError(name, value, "one of " + ", ".join(map(repr, allowed)), where)
