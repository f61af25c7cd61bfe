"""How each simulator is drawn, in figures and in the viewer: one colour, line style and fill
mode per name, the same everywhere."""

from __future__ import annotations

from dataclasses import dataclass

from ddxval.compare.pipeline.results import ScenarioResult
from ddxval.compare.simulators import registered
from ddxval.trajectory import Trajectory

ALIGNED = "reference_aligned"
"""The error budget's fully aligned reference, drawn as a third robot."""


@dataclass(frozen=True)
class Style:
    """Colour (0-255 RGB), matplotlib line style, Rerun fill mode, legend label."""

    rgb: tuple[int, int, int]
    linestyle: str | tuple[int, tuple[int, ...]]
    fill_mode: str
    label: str

    @property
    def color(self) -> tuple[float, float, float]:
        """The colour for matplotlib (0-1)."""
        r, g, b = self.rgb
        return (r / 255.0, g / 255.0, b / 255.0)


PAIR_RGB = (89, 89, 89)
"""The colour (0-255 RGB) of the distance between two compared simulators, in figures and in
the viewer (dashed, in figures, as the second of the two)."""

_FIXED = {
    "reference": ((31, 119, 180), "-", "solid"),
    "mujoco": ((255, 127, 14), "--", "densewireframe"),
    ALIGNED: ((44, 160, 44), ":", "majorwireframe"),
}
_SPARE_COLORS = [(148, 103, 189), (140, 86, 75), (227, 119, 194), (127, 127, 127),
                 (188, 189, 34), (23, 190, 207)]  # fmt: skip
_SPARE_DASHES: list[str | tuple[int, tuple[int, ...]]] = [
    "-.", (0, (5, 1)), (0, (1, 1)), (0, (3, 1, 1, 1, 1, 1)), (0, (8, 2, 2, 2)), (0, (2, 2))]
"""Colours and line styles of the other simulators, in load order: every one of the first
36 differs from all others in colour or dash (matplotlib's dash tuples: offset, on-off)."""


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
    rgb = _SPARE_COLORS[index % len(_SPARE_COLORS)]
    dashes = _SPARE_DASHES[(index + index // len(_SPARE_COLORS)) % len(_SPARE_DASHES)]
    return Style(rgb, dashes, "solid", label)


def curves(item: ScenarioResult) -> list[tuple[str, Trajectory]]:
    """(name, trajectory) of every simulator that ran, then the budget's aligned reference:
    every robot a figure or the viewer draws, each in its style."""
    shown = [
        (name, run.trajectory) for name, run in item.runs.items() if run.trajectory is not None
    ]
    if item.budget is not None:
        shown.append((ALIGNED, item.budget.aligned))
    return shown
