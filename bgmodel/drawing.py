"""Draw a bond graph to SVG or PNG with matplotlib (no LaTeX needed).

Drawn as in the textbooks: elements as ``kind:name`` labels, junctions as ``0``/``1`` with their
name as a subscript, bonds as lines with a half-arrow at the head (power direction), a causal
stroke across the end that receives the effort, detectors as full arrows. Positions come from the
caller (a mapping name -> (x, y)) or from a force-directed layout.
"""

from __future__ import annotations

import io
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from bgmodel.causality import CausalGraph, assign_causality
from bgmodel.graph import BondGraph

Position = tuple[float, float]
FILE_MODE = 0o644
"""Permissions of written drawings (temporary files start private)."""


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
    """Force-directed positions (Kamada-Kawai) for every element and detector."""
    import networkx as nx

    nx_graph = nx.Graph()
    nx_graph.add_nodes_from(graph.elements)
    nx_graph.add_edges_from((b.tail, b.head) for b in graph.bonds.values())
    for d in graph.detectors.values():
        nx_graph.add_edge(d.name, graph.detector_bond(d.name).tail if d.at is None else d.at)
    layout = nx.kamada_kawai_layout(nx_graph)
    return {name: (float(x), float(y)) for name, (x, y) in layout.items()}


def _label(graph: BondGraph, name: str) -> str:
    element = graph.elements[name]
    if element.kind in ("0", "1"):
        sub = name.split("_", 1)[1] if "_" in name else name
        return f"${element.kind}_{{\\mathrm{{{sub}}}}}$".replace("theta", "\\theta")
    return element.label


def draw(
    graph: BondGraph,
    path: str | Path,
    *,
    positions: Mapping[str, Position] | None = None,
    causality: CausalGraph | None = None,
    size_in: tuple[float, float] = (14.0, 9.0),
    title: str | None = None,
) -> Path:
    """Render ``graph`` to ``path`` (.svg or .png), written atomically; returns the path."""
    path = Path(path)
    if path.suffix not in (".svg", ".png"):
        raise ValueError(f"path must end in .svg or .png, got {path.name!r}")
    causal = causality or assign_causality(graph)
    where = dict(auto_layout(graph) if positions is None else positions)
    missing = sorted(set(graph.elements) - set(where))
    if missing:
        raise ValueError(f"no position for {', '.join(missing)}")
    fig = Figure(figsize=size_in)
    ax = fig.add_subplot()
    ax.set_axis_off()
    ax.set_aspect("equal")
    lengths = [np.hypot(*np.subtract(where[b.head], where[b.tail])) for b in graph.bonds.values()]
    unit = float(np.median(lengths)) if lengths else 1.0
    gap = 0.3 * unit  # keep bonds clear of the labels
    tick = 0.07 * unit

    for name in graph.elements:
        x, y = where[name]
        ax.text(x, y, _label(graph, name), ha="center", va="center", fontsize=10, zorder=3,
                bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none"})  # fmt: skip
    for bond in graph.bonds.values():
        a, b = np.array(where[bond.tail]), np.array(where[bond.head])
        direction = (b - a) / max(np.linalg.norm(b - a), 1e-12)
        normal = np.array([-direction[1], direction[0]])
        start, end = a + gap * direction, b - gap * direction
        ax.plot(*zip(start, end, strict=True), color="black", lw=1.2, zorder=2)
        barb = end - 1.6 * tick * direction + 1.2 * tick * normal  # half-arrow: one barb
        ax.plot(*zip(end, barb, strict=True), color="black", lw=1.2, zorder=2)
        stroke_at = end if causal.receiver[bond.name] == bond.head else start
        stroke = [stroke_at - tick * normal, stroke_at + tick * normal]
        ax.plot(*zip(*stroke, strict=True), color="crimson", lw=2.0, zorder=2)
        mid = (start + end) / 2 - 1.8 * tick * normal
        ax.text(*mid, bond.name, fontsize=6, color="grey", ha="center", va="center")
    for detector in graph.detectors.values():
        if detector.name not in where:
            continue
        if detector.at is None:  # on a bond: the arrow starts at the bond's middle
            bond = graph.bonds[detector.bond]  # type: ignore[index]
            a = (np.array(where[bond.tail]) + np.array(where[bond.head])) / 2
        else:
            a = np.array(where[detector.at])
        b = np.array(where[detector.name])
        ax.annotate("", xy=b, xytext=a, arrowprops={"arrowstyle": "-|>", "color": "tab:blue",
                    "shrinkA": 12, "shrinkB": 12})  # fmt: skip
        ax.text(*b, f"{detector.kind}:{detector.name}", fontsize=8, color="tab:blue",
                ha="center", va="center")  # fmt: skip
    ax.set_title(title or graph.name)
    ax.margins(0.05)
    return save_atomically(fig, path, dpi=110)
