"""The paper's figures from the reference model, and the bond-graph drawing."""

from __future__ import annotations

import struct
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from bgmodel.drawing import draw
from ddxval.reference.paper_figures import (
    DPI,
    FIGURE_SIZES_IN,
    FRICTIONS,
    friction_sweep,
    main,
    write_paper_figures,
    write_robot_drawing,
)
from ddxval.reference.robot import build_robot_graph, robot_layout

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) in pixels from a PNG's IHDR chunk; fails on anything else."""
    head = path.read_bytes()[:24]
    assert head[:8] == PNG_SIGNATURE and head[12:16] == b"IHDR", f"{path} is not a PNG"
    return struct.unpack(">II", head[16:24])


def assert_not_blank(path: Path) -> None:
    pixels = imread(path)[..., :3]  # floats in [0, 1]
    assert np.var(pixels) > 1e-3, f"{path} looks blank"


@pytest.fixture(scope="module")
def figures(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    return write_paper_figures(tmp_path_factory.mktemp("figures"))


def test_paper_figures_are_valid_pngs_of_the_expected_size(figures: list[Path]) -> None:
    assert [p.name for p in figures] == list(FIGURE_SIZES_IN)
    for path in figures:
        width_in, height_in = FIGURE_SIZES_IN[path.name]
        assert png_size(path) == (round(width_in * DPI), round(height_in * DPI))
        assert_not_blank(path)
    assert not list(figures[0].parent.glob(".*")), "temporary files left behind"


def test_friction_changes_the_left_wheel_force_transient() -> None:
    # Paper law: F1 = S * slip1 with S = mu m g / 2. Early on the chassis has barely moved, so
    # slip1 ~ r w1 with w1 set by the motor alone: F1 ~ S r w1(t) is proportional to mu.
    # The common (drive) slip mode then relaxes at rate S (r^2/J + 2/m) = 0.4125 S 1/s
    # (0.165 s at mu = 0.6), so the positive force peak comes earlier for larger mu; its
    # height is set mostly by the chassis inertia the wheels must accelerate, not by S. The
    # yaw (differential) mode relaxes at S (r^2/J + 2 l^2/Iz) = 0.0425 S 1/s (1.6 s at 0.6):
    # larger mu turns the robot faster, so the slower left wheel is dragged back harder.
    sweep = friction_sweep(FRICTIONS)
    early = [traj.F1[traj.t.searchsorted(0.01)] / mu for mu, traj in sweep.items()]
    assert np.ptp(early) < 0.02 * np.mean(early)  # the correction grows like S t
    peak_times = [traj.t[np.argmax(traj.F1)] for traj in sweep.values()]
    assert np.all(np.diff(peak_times) < 0)
    peaks = np.array([traj.F1.max() for traj in sweep.values()])
    troughs = np.array([traj.F1.min() for traj in sweep.values()])
    assert np.all(peaks > 0) and np.all(troughs < 0)
    assert np.ptp(peaks) > 0.01 * peaks.max()  # peaks differ between mu values
    assert np.all(np.diff(troughs) < -0.02)  # more friction, stronger braking of wheel 1


def test_main_writes_and_prints_every_figure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    main(["--out", str(tmp_path)])
    printed = capsys.readouterr().out.split()
    expected = ["fig2_bond_graph.png", "fig2_bond_graph_soft.png", "fig2_bond_graph_cone.png",
                "fig2_bond_graph_normal.png", *FIGURE_SIZES_IN]  # fmt: skip
    assert [Path(p).name for p in printed] == expected
    assert all(Path(p).is_file() for p in printed)


def test_robot_drawing_is_a_non_blank_png(tmp_path: Path) -> None:
    path = write_robot_drawing(tmp_path)
    assert path == tmp_path / "fig2_bond_graph.png"
    # the size follows the layout at 0.8 in per layout unit (110 dpi): the robot's layout spans
    # about 19 x 9.5 units with its labels, plus a 0.5 in title strip
    width, height = png_size(path)
    assert 1500 < width < 1900 and 750 < height < 1000
    assert_not_blank(path)


def test_draw_writes_a_valid_svg(tmp_path: Path) -> None:
    graph = build_robot_graph()
    path = draw(graph, tmp_path / "robot.svg", positions=robot_layout())
    root = ET.parse(path).getroot()
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    drawn = sum(1 for e in root.iter() if e.tag.endswith(("path", "use", "text")))
    assert drawn > 2 * len(graph.bonds)  # each bond is at least a line, a barb and a stroke


def test_draw_rejects_a_bad_suffix(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"\.svg or \.png.*robot\.pdf"):
        draw(build_robot_graph(), tmp_path / "robot.pdf", positions=robot_layout())
    assert not list(tmp_path.iterdir())


def test_draw_names_an_element_without_position(tmp_path: Path) -> None:
    positions = robot_layout()
    del positions["TF_l1"]
    with pytest.raises(ValueError, match=r"no position for TF_l1$"):
        draw(build_robot_graph(), tmp_path / "robot.png", positions=positions)
    assert not list(tmp_path.iterdir())
