"""Fonts of the figures: names and descriptions in any script draw as their own glyphs.

Matplotlib's DejaVu Sans has Latin, Greek and Cyrillic but no CJK ideographs, kana or hangul;
a figure drawn by a function that ``drawing`` wraps has, as per-glyph fallbacks, whichever of
``FALLBACK_FAMILIES`` is installed
(Debian: ``fonts-noto-cjk``, which ``.ci/run`` installs). A character that no installed font
has would draw as a box with a warning per glyph; ``drawable`` writes it as its code point
instead (``<U+4E2D>``), so a title stays readable and the run stays quiet.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import ParamSpec, TypeVar

import matplotlib
from matplotlib import font_manager

PRIMARY = "DejaVu Sans"
FALLBACK_FAMILIES = ("Noto Sans CJK JP", "Noto Sans CJK SC", "WenQuanYi Zen Hei",
                     "Droid Sans Fallback")  # fmt: skip
"""Fonts with CJK glyphs, tried in this order after DejaVu Sans."""


@functools.cache
def families() -> tuple[str, ...]:
    """DejaVu Sans, then the installed fallbacks."""
    installed = {font.name for font in font_manager.fontManager.ttflist}
    return (PRIMARY, *(name for name in FALLBACK_FAMILIES if name in installed))


Arguments = ParamSpec("Arguments")
Drawn = TypeVar("Drawn")


def drawing(function: Callable[Arguments, Drawn]) -> Callable[Arguments, Drawn]:
    """``function`` drawing its figure with ``families`` (each glyph from the first font that
    has it), matplotlib's settings put back after it: a text takes its fonts when it is made,
    and a setting made once, on import, would be lost to whatever restores them later."""

    @functools.wraps(function)
    def draw(*args: Arguments.args, **kwargs: Arguments.kwargs) -> Drawn:
        with matplotlib.rc_context({"font.family": list(families())}):
            return function(*args, **kwargs)

    return draw


@functools.cache
def _characters() -> frozenset[int]:
    """Every code point some font of ``families`` has."""
    covered: set[int] = set()
    for family in families():
        path = font_manager.findfont(font_manager.FontProperties(family=family),
                                     fallback_to_default=False)  # fmt: skip
        covered |= set(font_manager.get_font(path).get_charmap())
    return frozenset(covered)


def drawable(text: str) -> str:
    """``text`` with every character no installed font has written as ``<U+XXXX>``."""
    if text.isascii():
        return text
    covered = _characters()
    return "".join(c if ord(c) in covered or c.isspace() else f"<U+{ord(c):04X}>" for c in text)
