"""How each simulator is drawn, in figures and in the viewer: one colour, line style and fill
mode per name, the same everywhere."""

from __future__ import annotations

from dataclasses import dataclass

from ddxval.compare.simulators import registered

ALIGNED = "reference_aligned"
"""The error budget's fully aligned reference, drawn as a third robot."""


@dataclass(frozen=True)
class Style:
    """Colour (0-255 RGB), matplotlib line style, Rerun fill mode, legend label."""

    rgb: tuple[int, int, int]
    linestyle: str
    fill_mode: str
    label: str

    @property
    def color(self) -> tuple[float, float, float]:
        """The colour for matplotlib (0-1)."""
        r, g, b = self.rgb
        return (r / 255.0, g / 255.0, b / 255.0)


_FIXED = {
    "reference": ((31, 119, 180), "-", "solid"),
    "mujoco": ((255, 127, 14), "--", "densewireframe"),
    ALIGNED: ((44, 160, 44), ":", "majorwireframe"),
}
_SPARE = [((148, 103, 189), "-."), ((140, 86, 75), (0, (5, 1))), ((227, 119, 194), (0, (1, 1)))]


def style(name: str) -> Style:
    """The style of simulator ``name`` (fixed for the built-in ones, a spare one otherwise)."""
    simulators = registered()
    label = simulators[name].label if name in simulators else name.replace("_", " ")
    if name == ALIGNED:
        label = "reference aligned to MuJoCo (budget)"
    if name in _FIXED:
        rgb, linestyle, fill = _FIXED[name]
        return Style(rgb, linestyle, fill, label)
    others = [n for n in simulators if n not in _FIXED]
    index = others.index(name) if name in others else len(others)
    rgb, linestyle = _SPARE[index % len(_SPARE)]
    return Style(rgb, linestyle if isinstance(linestyle, str) else "-.", "solid", label)
