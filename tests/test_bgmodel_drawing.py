"""Drawings that read: in the rendered figure no text box overlaps another, no line runs
through a text, and the title is clear of the graph (the robot as the paper arranges it, with
the soft contact law, and graphs laid out by networkx)."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.lines import Line2D
from matplotlib.text import Text

from bgmodel import C, I, OneJunction, R, Se, ZeroJunction
from bgmodel.drawing import draw, render
from bgmodel.graph import BondGraph
from ddxval.reference.paper_figures import SOFT_EFFECTS
from ddxval.reference.robot import GraphStructure, build_robot_graph, robot_layout


def ladder(sections: int) -> BondGraph:
    g = BondGraph(f"ladder of {sections} sections")
    g.add(Se("U", 1.0))
    previous = "U"
    for k in range(1, sections + 1):
        g.add(OneJunction(f"1_{k}"), R(f"R{k}", 1.0), I(f"L{k}", 0.1), ZeroJunction(f"0_{k}"),
              C(f"C{k}", 0.01))  # fmt: skip
        for tail, head in ((previous, f"1_{k}"), (f"1_{k}", f"R{k}"), (f"1_{k}", f"L{k}"),
                           (f"1_{k}", f"0_{k}"), (f"0_{k}", f"C{k}")):  # fmt: skip
            g.bond(tail, head)
        previous = f"0_{k}"
    g.integrate("charge", g.detect_flow("i", "1_1"))
    return g


def overlaps_in_figure(figure: object) -> tuple[list[tuple[str, str]], list[str]]:
    """From the rendered figure itself (pixels): pairs of texts whose boxes overlap, and
    texts a drawn line passes through."""
    canvas = FigureCanvasAgg(figure)  # type: ignore[arg-type]
    canvas.draw()
    renderer = canvas.get_renderer()
    texts = [t for t in figure.findobj(Text) if t.get_text() and t.get_visible()]  # type: ignore[attr-defined]
    boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in texts]
    pairs = [(a, b) for (a, ba), (b, bb) in itertools.combinations(boxes, 2) if ba.overlaps(bb)]
    crossed = []
    for line in figure.findobj(Line2D):  # type: ignore[attr-defined]
        if not line.get_visible() or len(line.get_xydata()) < 2:
            continue
        points = line.get_transform().transform(line.get_xydata())
        for name, box in boxes:
            for (x0, y0), (x1, y1) in itertools.pairwise(points):
                # sample the segment: a point strictly inside the text box is a crossing
                s = np.linspace(0.0, 1.0, 50)
                xs, ys = x0 + s * (x1 - x0), y0 + s * (y1 - y0)
                inside = (xs > box.x0 + 1) & (xs < box.x1 - 1)
                inside &= (ys > box.y0 + 1) & (ys < box.y1 - 1)
                if np.any(inside):
                    crossed.append(name)
    return pairs, crossed


@pytest.mark.parametrize("law", ["paper", "soft"])
def test_the_robot_drawing_has_no_overlapping_text(law: str) -> None:
    effects = SOFT_EFFECTS if law == "soft" else ()
    graph = build_robot_graph(GraphStructure(law, effects))
    drawing = render(graph, positions=robot_layout(law, effects), title="A long title " * 8)
    pairs, crossed = overlaps_in_figure(drawing.figure)
    assert pairs == [] and crossed == []
    shown = {text for text, _ in drawing.boxes}
    assert set(graph.bonds) <= shown  # every bond's name found a free spot


def test_a_networkx_layout_draws_without_overlaps(tmp_path: Path) -> None:
    graph = ladder(3)
    drawing = render(graph)
    pairs, crossed = overlaps_in_figure(drawing.figure)
    assert pairs == [] and crossed == []
    assert draw(graph, tmp_path / "ladder.png").stat().st_size > 10_000


def test_the_overlap_count_sees_an_overlap_when_there_is_one() -> None:
    # Two elements at one spot: their labels overlap, and the check must say so.
    graph = ladder(1)
    positions = {name: (float(i), 0.0) for i, name in enumerate(graph.elements)}
    positions["C1"] = positions["R1"]
    pairs, _ = overlaps_in_figure(render(graph, positions=positions).figure)
    assert ("R:R1", "C:C1") in pairs or ("C:C1", "R:R1") in pairs
