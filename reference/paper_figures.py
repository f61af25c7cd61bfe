"""The seed paper's result figures (Joshi et al., Figs. 4, 5 and 6) and its bond graph (Fig. 2),
reproduced from the bond-graph reference alone: paper contact law, 20 s, constant voltages.

Usage: ``python -m ddxval.reference.paper_figures [--out DIR]`` (default ``out/paper_figures``).

Figures are PNG files of fixed pixel size (``FIGURE_SIZES_IN`` times ``DPI``), written
atomically (a temporary name in the target directory, then renamed).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.figure import Figure

from bgmodel.drawing import draw
from ddxval import Trajectory, paper_scenario
from ddxval.files import save_figure
from ddxval.reference.options import SOFT_EFFECTS, ReferenceOptions
from ddxval.reference.robot import GraphStructure, build_robot_graph, robot_layout
from ddxval.reference.simulator import NAME, simulate_reference

DURATION_S = 20.0
FRICTIONS = (0.5, 0.6, 0.7, 0.8)
DPI = 100
FIGURE_SIZES_IN: dict[str, tuple[float, float]] = {
    "fig4_equal_voltages.png": (10.0, 4.0),
    "fig5_different_voltages.png": (10.0, 8.0),
    "fig6_friction.png": (10.0, 4.0),
}
"""File name -> figure size, inches (pixels = inches * DPI)."""


def paper_trajectory(left_V: float, right_V: float, mu: float = 0.6) -> Trajectory:
    """The reference trajectory of a 20 s constant-voltage paper scenario (paper contact law)."""
    name = f"paper_{left_V:g}V_{right_V:g}V_mu{mu:g}".replace(".", "p")
    scenario = paper_scenario(name, left_V, right_V, mu=mu, duration_s=DURATION_S)
    return simulate_reference(scenario.with_options(NAME, ReferenceOptions(contact_law="paper")))


def friction_sweep(mus: Sequence[float] = FRICTIONS) -> dict[float, Trajectory]:
    """Fig. 6's runs: U1 = 10 V, U2 = 15 V for each friction coefficient mu."""
    return {mu: paper_trajectory(10.0, 15.0, mu) for mu in mus}


def _panel(ax: Axes, letter: str, title: str, xlabel: str, ylabel: str) -> None:
    ax.set_title(f"({letter}) {title}", loc="left")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)


def _wheel_speeds(ax: Axes, letter: str, traj: Trajectory) -> None:
    ax.plot(traj.t, traj.w1, label=r"$\omega_1$ (left)")
    ax.plot(traj.t, traj.w2, "--", label=r"$\omega_2$ (right)")
    _panel(ax, letter, "Angular velocities", "time t (s)", "wheel angular velocity (rad/s)")
    ax.legend()


def _path(ax: Axes, letter: str, traj: Trajectory, label: str) -> None:
    ax.plot(traj.x, traj.y, label=label)
    _panel(ax, letter, "Trajectory", "x (m)", "y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend()


def _new_figure(name: str) -> Figure:
    return Figure(figsize=FIGURE_SIZES_IN[name], dpi=DPI, layout="constrained")


def figure4(traj: Trajectory) -> Figure:
    """Fig. 4, U1 = U2 = 10 V: (a) wheel angular velocities, (b) trajectory."""
    fig = _new_figure("fig4_equal_voltages.png")
    a, b = fig.subplots(1, 2)
    _wheel_speeds(a, "a", traj)
    _path(b, "b", traj, "centre of mass")
    fig.suptitle("Equal input voltages U1 = U2 = 10 V (paper Fig. 4)")
    return fig


def figure5(traj: Trajectory) -> Figure:
    """Fig. 5, U1 = 10 V, U2 = 15 V: (a) angular velocities, (b) trajectory, (c) orientation,
    (d) centre-of-mass speed."""
    fig = _new_figure("fig5_different_voltages.png")
    (a, b), (c, d) = fig.subplots(2, 2)
    _wheel_speeds(a, "a", traj)
    _path(b, "b", traj, "centre of mass")
    c.plot(traj.t, traj.theta, label=r"$\theta$")
    _panel(c, "c", "Orientation", "time t (s)", r"orientation $\theta$ (rad)")
    c.legend()
    d.plot(traj.t, traj.v, label="v")
    _panel(d, "d", "Velocity of the centre of mass", "time t (s)", "speed v (m/s)")
    d.legend()
    fig.suptitle("Different input voltages U1 = 10 V, U2 = 15 V (paper Fig. 5)")
    return fig


def figure6(sweep: dict[float, Trajectory]) -> Figure:
    """Fig. 6, U1 = 10 V, U2 = 15 V, one curve per mu: (a) trajectories, (b) left-wheel force."""
    fig = _new_figure("fig6_friction.png")
    a, b = fig.subplots(1, 2)
    for mu, traj in sweep.items():
        a.plot(traj.x, traj.y, label=f"$\\mu$ = {mu:g}")
        b.plot(traj.t, traj.F1, label=f"$\\mu$ = {mu:g}")
    _panel(a, "a", "Trajectories", "x (m)", "y (m)")
    a.set_aspect("equal", adjustable="datalim")
    a.legend()
    _panel(b, "b", "Left wheel force", "time t (s)", "wheel force $F_1$ (N)")
    b.legend()
    fig.suptitle("Friction coefficients, U1 = 10 V, U2 = 15 V (paper Fig. 6)")
    return fig


def write_paper_figures(out_dir: Path) -> list[Path]:
    """Simulate the paper's scenarios and write Figs. 4, 5, 6 as PNG; returns the paths."""
    out_dir = Path(out_dir)
    figures = {
        "fig4_equal_voltages.png": figure4(paper_trajectory(10.0, 10.0)),
        "fig5_different_voltages.png": figure5(paper_trajectory(10.0, 15.0)),
        "fig6_friction.png": figure6(friction_sweep()),
    }
    return [save_figure(fig, out_dir / name, dpi=DPI) for name, fig in figures.items()]


def write_robot_drawing(out_dir: Path) -> Path:
    """Draw the robot's bond graph (paper Fig. 2) to ``out_dir/fig2_bond_graph.png``."""
    return draw(build_robot_graph(), Path(out_dir) / "fig2_bond_graph.png",
                positions=robot_layout(),
                title="Differential-drive robot bond graph (paper Fig. 2)")  # fmt: skip


def write_soft_robot_drawing(out_dir: Path) -> Path:
    """Draw the robot with MuJoCo's soft contact (every effect) to ``fig2_bond_graph_soft.png``."""
    graph = build_robot_graph(GraphStructure("soft", SOFT_EFFECTS))
    return draw(graph, Path(out_dir) / "fig2_bond_graph_soft.png",
                positions=robot_layout("soft", SOFT_EFFECTS),
                title="The robot with MuJoCo's soft contact (soft law: creep, rolling radius, "
                      "side-slip, contact inertia)")  # fmt: skip


def write_cone_robot_drawing(out_dir: Path) -> Path:
    """Draw the robot with MuJoCo's friction cone in the graph, one IR-field per wheel (the
    height held, ``reference.cone_field``), to ``fig2_bond_graph_cone.png``."""
    effects = SOFT_EFFECTS[:3]
    graph = build_robot_graph(GraphStructure("soft", effects, cone_field=True))
    return draw(graph, Path(out_dir) / "fig2_bond_graph_cone.png",
                positions=robot_layout("soft", effects, cone_field=True),
                title="The robot with MuJoCo's friction cone: each wheel's rows one IR-field "
                      "(height held)")  # fmt: skip


def write_normal_robot_drawing(out_dir: Path) -> Path:
    """Draw the robot with MuJoCo's friction cone and normal dynamics in the graph (each wheel's
    field on its slip, the lateral and the chassis' vertical junction, ``reference.cone_field``)
    to ``fig2_bond_graph_normal.png``."""
    effects = SOFT_EFFECTS
    graph = build_robot_graph(GraphStructure("soft", effects, cone_field=True))
    return draw(graph, Path(out_dir) / "fig2_bond_graph_normal.png",
                positions=robot_layout("soft", effects, cone_field=True),
                title="The robot with MuJoCo's friction cone and normal dynamics: each wheel's "
                      "rows one IR-field, the chassis' height free")  # fmt: skip


def main(argv: Sequence[str] | None = None) -> None:
    """Command line: write Figs. 2, 4, 5, 6 to ``--out`` and print their paths."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/paper_figures"),
                        help="output directory (default: out/paper_figures)")  # fmt: skip
    args = parser.parse_args(argv)
    drawings = [write_robot_drawing(args.out), write_soft_robot_drawing(args.out),
                write_cone_robot_drawing(args.out),
                write_normal_robot_drawing(args.out)]  # fmt: skip
    for path in [*drawings, *write_paper_figures(args.out)]:
        print(path)


if __name__ == "__main__":
    main()
