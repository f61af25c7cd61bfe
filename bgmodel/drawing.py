"""Draw a bond graph to SVG or PNG with matplotlib (no LaTeX needed), labels that read.

Drawn as in the textbooks: elements as ``kind:name`` labels, junctions as ``0``/``1`` with their
name as a subscript, bonds as lines with a half-arrow at the head (power direction), a causal
stroke across the end that receives the effort, detectors as full arrows to their label.
Positions come from the caller (a mapping name -> (x, y), e.g. a paper's own arrangement) or
from networkx's Kamada-Kawai layout, scaled so that bonds are long enough for their labels.

Legibility is by construction, not by luck:

- the figure has a fixed scale (``unit_in`` inches per layout unit), so every label's extent
  is measured in layout units before anything is drawn;
- every line (bond, barb, stroke, detector arrow) starts and ends at the border of its end
  elements' label boxes, with a pad, so no line runs into the label it connects;
- a bond's name is placed at the first of several candidate spots along either side of the
  bond whose box touches no other label and no line;
- the axes span every box, and the title has its own strip above them.

``render`` returns the matplotlib figure (``Drawing.figure``) with the boxes and segments it
placed, so tests can check the picture for overlaps; ``draw`` writes it atomically.
"""

from __future__ import annotations

import io
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from matplotlib.text import Text

from bgmodel.causality import CausalGraph, assign_causality
from bgmodel.graph import BondGraph

Position = tuple[float, float]
Box = tuple[float, float, float, float]  # x0, y0, x1, y1 in layout units
Segment = tuple[float, float, float, float]  # x0, y0, x1, y1
FILE_MODE = 0o644
"""Permissions of written drawings (temporary files start private)."""
UNIT_IN = 0.8
"""Inches per layout unit: labels of 10 pt fit between elements 1.6 units apart."""
DPI = 110
ELEMENT_PT, BOND_PT, DETECTOR_PT, TITLE_PT = 10.0, 6.5, 8.0, 12.0
PAD = 0.06  # layout units between a label's box and a line or another label
TITLE_STRIP_IN = 0.5


def save_atomically(fig: Figure, path: Path, dpi: float) -> Path:
    """Render ``fig`` in the format of ``path``'s suffix, write it beside the target under a
    temporary name and rename it into place, so a crash never leaves half a file."""
    FigureCanvasAgg(fig)
    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix.removeprefix("."), dpi=dpi)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as file:
            file.write(buffer.getvalue())
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def auto_layout(graph: BondGraph) -> dict[str, Position]:
    """Kamada-Kawai positions (networkx) for every element and detector, scaled so that the
    median bond is 2 layout units long (room for two labels and the bond's name)."""
    import networkx as nx

    nx_graph = nx.Graph()
    nx_graph.add_nodes_from(graph.elements)
    nx_graph.add_edges_from((b.tail, b.head) for b in graph.bonds.values())
    for d in graph.detectors.values():
        nx_graph.add_edge(d.name, graph.detector_bond(d.name).tail if d.at is None else d.at)
    layout = nx.kamada_kawai_layout(nx_graph)
    lengths = [np.hypot(*np.subtract(layout[u], layout[v])) for u, v in nx_graph.edges]
    factor = 2.0 / float(np.median(lengths)) if lengths else 1.0
    return {name: (float(x) * factor, float(y) * factor) for name, (x, y) in layout.items()}


def _label(graph: BondGraph, name: str) -> str:
    element = graph.elements[name]
    if element.kind in ("0", "1"):
        sub = name.split(".")[-1].split("_", 1)
        sub_text = sub[1] if len(sub) > 1 else sub[0]
        return f"${element.kind}_{{\\mathrm{{{sub_text}}}}}$".replace("theta", "\\theta")
    return element.label


@dataclass
class Drawing:
    """A rendered bond graph: the figure, and what was placed on it (layout units).

    Attributes:
        figure: the matplotlib figure.
        boxes: every label's box, by the text it shows (element, bond and detector labels).
        segments: every line drawn (bonds, barbs, causal strokes, detector arrows).
    """

    figure: Figure
    boxes: list[tuple[str, Box]] = field(default_factory=list)
    segments: list[Segment] = field(default_factory=list)


def render(
    graph: BondGraph,
    *,
    positions: Mapping[str, Position] | None = None,
    causality: CausalGraph | None = None,
    title: str | None = None,
    unit_in: float = UNIT_IN,
) -> Drawing:
    """Lay out and draw ``graph`` (see the module docstring)."""
    causal = causality or assign_causality(graph)
    where = {k: np.array(v, dtype=float) for k, v in (
        auto_layout(graph) if positions is None else positions).items()}  # fmt: skip
    missing = sorted(set(graph.elements) - set(where))
    if missing:
        raise ValueError(f"no position for {', '.join(missing)}")
    measure = _Measure(unit_in)
    labels = {name: _label(graph, name) for name in graph.elements}
    labels |= {d.name: f"{d.kind}:{d.name}" for d in graph.detectors.values() if d.name in where}
    sizes = {name: ELEMENT_PT if name in graph.elements else DETECTOR_PT for name in labels}
    placed = _Placed({name: measure.box(text, where[name], sizes[name])
                      for name, text in labels.items()})  # fmt: skip
    _place_lines(graph, causal, where, placed)
    lines = [*placed.segments, *placed.strokes]
    taken = list(placed.boxes.values())
    for bond in graph.bonds.values():
        start, end = placed.bond_lines[bond.name]
        box = _place_beside(measure, bond.name, start, end, taken, lines)
        if box is not None:
            placed.bond_boxes[bond.name] = box
            taken.append(box)
    return _paint(graph, labels, placed, title or graph.name, unit_in)


@dataclass
class _Placed:
    """Label boxes (by element or detector name), bond-name boxes and lines, layout units."""

    boxes: dict[str, Box]
    bond_boxes: dict[str, Box] = field(default_factory=dict)
    segments: list[Segment] = field(default_factory=list)  # bonds, barbs, detector arrows
    strokes: list[Segment] = field(default_factory=list)  # causal strokes
    arrows: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    bond_lines: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)


def _place_lines(graph: BondGraph, causal: CausalGraph, where: dict[str, np.ndarray],
                 placed: _Placed) -> None:  # fmt: skip
    """Bonds (line, barb, causal stroke) and detector arrows, clipped to the label boxes."""
    tick = 0.09
    boxes = placed.boxes
    for bond in graph.bonds.values():
        a, b = where[bond.tail], where[bond.head]
        start = _exit(a, b, _grow(boxes[bond.tail], PAD))
        end = _exit(b, a, _grow(boxes[bond.head], PAD))
        direction = (end - start) / max(np.linalg.norm(end - start), 1e-12)
        normal = np.array([-direction[1], direction[0]])
        barb = end - 1.6 * tick * direction + 1.2 * tick * normal  # half-arrow: one barb
        stroke_at = end if causal.receiver[bond.name] == bond.head else start
        placed.segments += [(*start, *end), (*end, *barb)]
        placed.strokes.append((*(stroke_at - tick * normal), *(stroke_at + tick * normal)))
        placed.bond_lines[bond.name] = (start, end)
    for detector in graph.detectors.values():
        if detector.name not in boxes:
            continue
        if detector.at is None:  # on a bond: the arrow starts at the bond's middle
            start, end = placed.bond_lines[detector.bond]  # type: ignore[index]
            a = (start + end) / 2
        else:
            a = _exit(where[detector.at], where[detector.name], _grow(boxes[detector.at], PAD))
        b = _exit(where[detector.name], a, _grow(boxes[detector.name], PAD))
        placed.arrows.append((a, b))
        placed.segments.append((*a, *b))


def _paint(graph: BondGraph, labels: dict[str, str], placed: _Placed, title: str,
           unit_in: float) -> Drawing:  # fmt: skip
    """The figure: axes spanning every box and line at ``unit_in``, a title strip above."""
    boxes = [*placed.boxes.values(), *placed.bond_boxes.values()]
    lines = [*placed.segments, *placed.strokes]
    xs = [v for b in boxes for v in (b[0], b[2])] + [v for s in lines for v in (s[0], s[2])]
    ys = [v for b in boxes for v in (b[1], b[3])] + [v for s in lines for v in (s[1], s[3])]
    x0, x1, y0, y1 = min(xs) - 0.3, max(xs) + 0.3, min(ys) - 0.3, max(ys) + 0.3
    width_in, height_in = (x1 - x0) * unit_in, (y1 - y0) * unit_in
    fig = Figure(figsize=(width_in, height_in + TITLE_STRIP_IN), dpi=DPI)
    ax = fig.add_axes((0.0, 0.0, 1.0, height_in / (height_in + TITLE_STRIP_IN)))
    ax.set_axis_off()
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    drawing = Drawing(fig, segments=lines)
    for name, box in placed.boxes.items():
        element = name in graph.elements
        _text(ax, labels[name], box, ELEMENT_PT if element else DETECTOR_PT,
              "black" if element else "tab:blue")  # fmt: skip
        drawing.boxes.append((labels[name], box))
    for name, box in placed.bond_boxes.items():
        _text(ax, name, box, BOND_PT, "grey")
        drawing.boxes.append((name, box))
    for x_0, y_0, x_1, y_1 in placed.segments[: 2 * len(graph.bonds)]:
        ax.plot([x_0, x_1], [y_0, y_1], color="black", lw=1.1, solid_capstyle="butt", zorder=2)
    for x_0, y_0, x_1, y_1 in placed.strokes:
        ax.plot([x_0, x_1], [y_0, y_1], color="crimson", lw=2.0, solid_capstyle="butt",
                zorder=2)  # fmt: skip
    for a, b in placed.arrows:  # a line and a filled head at the label
        ax.plot([a[0], b[0]], [a[1], b[1]], color="tab:blue", lw=1.1, zorder=3)
        direction = (b - a) / max(np.linalg.norm(b - a), 1e-12)
        normal = np.array([-direction[1], direction[0]])
        head = [b, b - 0.16 * direction + 0.06 * normal, b - 0.16 * direction - 0.06 * normal]
        ax.add_patch(Polygon(head, closed=True, color="tab:blue", zorder=3))
    fig.text(0.5, 1.0 - 0.5 * TITLE_STRIP_IN / (height_in + TITLE_STRIP_IN), title,
             ha="center", va="center", fontsize=TITLE_PT)  # fmt: skip
    return drawing


def draw(
    graph: BondGraph,
    path: str | Path,
    *,
    positions: Mapping[str, Position] | None = None,
    causality: CausalGraph | None = None,
    title: str | None = None,
    unit_in: float = UNIT_IN,
) -> Path:
    """Render ``graph`` to ``path`` (.svg or .png), written atomically; returns the path."""
    path = Path(path)
    if path.suffix not in (".svg", ".png"):
        raise ValueError(f"path must end in .svg or .png, got {path.name!r}")
    drawing = render(graph, positions=positions, causality=causality, title=title,
                     unit_in=unit_in)  # fmt: skip
    return save_atomically(drawing.figure, path, dpi=DPI)


class _Measure:
    """Text extents in layout units at a fixed scale (inches per unit)."""

    def __init__(self, unit_in: float) -> None:
        self.unit_in = unit_in
        self.figure = Figure(dpi=DPI)
        self.renderer = FigureCanvasAgg(self.figure).get_renderer()

    def size(self, text: str, points: float) -> tuple[float, float]:
        artist = Text(0.0, 0.0, text, fontsize=points, figure=self.figure)
        extent = artist.get_window_extent(self.renderer)
        scale = DPI * self.unit_in
        return extent.width / scale + 2 * 0.03, extent.height / scale + 2 * 0.02

    def box(self, text: str, centre: np.ndarray, points: float) -> Box:
        w, h = self.size(text, points)
        return (centre[0] - w / 2, centre[1] - h / 2, centre[0] + w / 2, centre[1] + h / 2)


def _text(ax: object, text: str, box: Box, points: float, color: str) -> None:
    x, y = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
    ax.text(x, y, text, ha="center", va="center", fontsize=points, color=color,  # type: ignore[attr-defined]
            zorder=4)  # fmt: skip


def _grow(box: Box, pad: float) -> Box:
    return (box[0] - pad, box[1] - pad, box[2] + pad, box[3] + pad)


def _exit(inside: np.ndarray, toward: np.ndarray, box: Box) -> np.ndarray:
    """Where the ray from ``inside`` (in ``box``) toward ``toward`` leaves the box."""
    d = toward - inside
    limits = []
    for axis, (lo, hi) in enumerate(((box[0], box[2]), (box[1], box[3]))):
        if d[axis] > 0:
            limits.append((hi - inside[axis]) / d[axis])
        elif d[axis] < 0:
            limits.append((lo - inside[axis]) / d[axis])
    s = min(limits) if limits else 0.0
    return inside + min(s, 1.0) * d


def overlaps(a: Box, b: Box) -> bool:
    """Whether two boxes share area."""
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def crosses(segment: Segment, box: Box) -> bool:
    """Whether a line segment passes through a box's interior (Liang-Barsky clipping)."""
    x0, y0, x1, y1 = segment
    dx, dy = x1 - x0, y1 - y0
    lo, hi = 0.0, 1.0
    for p, q in ((-dx, x0 - box[0]), (dx, box[2] - x0), (-dy, y0 - box[1]), (dy, box[3] - y0)):
        if p == 0.0:
            if q <= 0.0:
                return False
            continue
        r = q / p
        if p < 0.0:
            lo = max(lo, r)
        else:
            hi = min(hi, r)
        if lo >= hi:
            return False
    return True


def _place_beside(measure: _Measure, text: str, start: np.ndarray, end: np.ndarray,
                  taken: list[Box], lines: list[Segment]) -> Box | None:  # fmt: skip
    """A box for a bond's name beside the bond, touching no box and no line; the first
    free one of several spots along either side, else None (the name is left out)."""
    w, h = measure.size(text, BOND_PT)
    direction = (end - start) / max(np.linalg.norm(end - start), 1e-12)
    normal = np.array([-direction[1], direction[0]])
    clear = 0.5 * (abs(w * normal[0]) + abs(h * normal[1])) + 0.05  # the box's reach across
    for fraction in (0.5, 0.35, 0.65, 0.2, 0.8):
        for side in (-1.0, 1.0):
            for extra in (0.0, 0.12):
                centre = start + fraction * (end - start) + side * (clear + extra) * normal
                box = (centre[0] - w / 2, centre[1] - h / 2, centre[0] + w / 2, centre[1] + h / 2)
                padded = _grow(box, 0.02)
                if any(overlaps(padded, other) for other in taken):
                    continue
                if any(crosses(line, padded) for line in lines):
                    continue
                return box
    return None


__all__ = ["Drawing", "auto_layout", "crosses", "draw", "overlaps", "render", "save_atomically"]
