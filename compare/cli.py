"""The ``ddxval`` command line: run the comparison suite, list scenarios, view the recording."""

from __future__ import annotations

import argparse
import platform
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import mujoco
import rerun

from compare.scenario_file import builtin_scenarios, load_scenario_file
from compare.tolerances import load_tolerances
from ddxval.errors import ParameterError, SimulationError
from ddxval.scenario import Scenario

DEFAULT_OUT = Path("out")
DEFAULT_TOLERANCES = Path(__file__).with_name("tolerances.toml")
RECORDING = "ddxval.rrd"
SCREENSHOT_SCENARIO = "paper_10_15"


def _say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _select(files: Sequence[str], names: Sequence[str]) -> list[Scenario]:
    """Scenarios from files (or the built-in suite), optionally only those named."""
    pool: list[Scenario] = []
    for file in files:
        pool += load_scenario_file(file)
    if not files:
        pool = builtin_scenarios()
    if not names:
        return pool
    by_name = {s.name: s for s in pool}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise ParameterError("--scenario", unknown[0], "one of " + ", ".join(by_name))
    return [by_name[n] for n in names]


def cmd_list(args: argparse.Namespace) -> int:
    for scenario in _select(args.file, ()):
        law = scenario.reference.contact_law
        print(f"{scenario.name:24s} {scenario.duration_s:5.1f} s  {law:8s} {scenario.description}")
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from compare.report import write_report
    from compare.rerun_log import write_recording
    from compare.suite import findings, run_suite

    scenarios = _select(args.file, args.scenario)
    names = [s.name for s in scenarios]
    tolerances = None
    if args.tolerances != "none":
        known = {s.name for s in builtin_scenarios()} | set(names)
        tolerances = load_tolerances(args.tolerances, scenario_names=known)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _say(f"ddxval: comparing {len(scenarios)} scenarios on bgmodel and MuJoCo {mujoco.__version__}")
    start = time.perf_counter()
    results = run_suite(
        scenarios, tolerances=tolerances, progress=_say, uncertainty=not args.no_uncertainty
    )
    simulated = time.perf_counter() - start
    recording = None
    if not args.no_recording:
        recording = write_recording(results, out / RECORDING)
        _say(f"recording: {recording}")
    shot = None
    if recording is not None and not args.no_screenshot:
        shot = _screenshot(recording, out / "rerun_viewer.png", names)
    extra = {
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "rerun-sdk": rerun.__version__,
        "simulation and metrics wall time (s)": f"{simulated:.1f}",
        "tolerances": str(args.tolerances),
    }
    report = write_report(results, out / "report", findings=findings(results), screenshot=shot,
                          extra=extra)  # fmt: skip
    _say(f"report: {report}")
    failures = [line for r in results for line in r.failures]
    if tolerances is not None:
        uncovered = tolerances.unbounded(names)
        if uncovered:
            _say(f"note: {len(uncovered)} scenarios have metrics without bounds")
    for line in failures:
        _say(f"FAIL {line}")
    passed = sum(1 for r in results if not r.failures)
    elapsed = time.perf_counter() - start
    _say(f"{passed} of {len(results)} scenarios within tolerance; {elapsed:.1f} s")
    return 1 if failures else 0


def _screenshot(recording: Path, png: Path, names: Sequence[str]) -> Path | None:
    from compare.viewer import ViewerUnavailableError, screenshot

    scenario = SCREENSHOT_SCENARIO if SCREENSHOT_SCENARIO in names else names[0]
    try:
        screenshot(recording, png, scenario=scenario)
    except (ViewerUnavailableError, TimeoutError) as exc:
        _say(f"note: no viewer screenshot ({exc}); the report goes without it")
        return None
    _say(f"screenshot: {png}")
    return png


def cmd_view(args: argparse.Namespace) -> int:
    from compare.viewer import open_viewer, screenshot

    recording = Path(args.recording)
    if not recording.exists():
        raise ParameterError("recording", str(recording), "an existing .rrd (run `ddxval run`)")
    if args.screenshot:
        screenshot(recording, Path(args.screenshot), scenario=args.scenario, time_s=args.time)
        _say(f"screenshot: {args.screenshot}")
    else:
        open_viewer(recording)
    return 0


def cmd_figures(args: argparse.Namespace) -> int:
    from bgmodel.paper_figures import write_paper_figures, write_robot_drawing

    out = Path(args.out)
    for path in [*write_paper_figures(out), write_robot_drawing(out)]:
        print(path)
    return 0


def cmd_equations(args: argparse.Namespace) -> int:
    from bgmodel.robot import robot_model

    eq = robot_model(args.contact_law).equations
    print(eq.to_latex() if args.latex else eq.to_text())
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ddxval",
        description="Cross-validate a differential-drive robot: bond-graph reference vs MuJoCo.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run the comparison suite (default: the built-in one)")
    run.add_argument("--out", default=str(DEFAULT_OUT), help="output directory (default: out)")
    run.add_argument("--file", action="append", default=[], help="a scenario TOML file")
    run.add_argument("--scenario", action="append", default=[], help="only this scenario")
    run.add_argument("--tolerances", default=str(DEFAULT_TOLERANCES),
                     help="tolerance TOML file, or 'none'")  # fmt: skip
    run.add_argument("--no-recording", action="store_true", help="skip the Rerun recording")
    run.add_argument("--no-screenshot", action="store_true", help="skip the viewer screenshot")
    run.add_argument("--no-uncertainty", action="store_true",
                     help="skip the second runs that estimate numerical uncertainty")  # fmt: skip
    run.set_defaults(handler=cmd_run)

    listing = sub.add_parser("list", help="list scenarios")
    listing.add_argument("--file", action="append", default=[], help="a scenario TOML file")
    listing.set_defaults(handler=cmd_list)

    view = sub.add_parser("view", help="open the recording in the Rerun viewer")
    view.add_argument("recording", nargs="?", default=str(DEFAULT_OUT / RECORDING))
    view.add_argument("--screenshot", metavar="PNG", help="render headless to a PNG instead")
    view.add_argument("--scenario", help="the scenario tab to show")
    view.add_argument("--time", type=float, default=None, help="sim_time to pause at, s")
    view.set_defaults(handler=cmd_view)

    figures = sub.add_parser("figures", help="the paper's Figs. 2, 4-6 from the reference model")
    figures.add_argument("--out", default=str(DEFAULT_OUT / "paper_figures"))
    figures.set_defaults(handler=cmd_figures)

    equations = sub.add_parser("equations", help="print the reference model's state equations")
    equations.add_argument("--contact-law", default="paper", choices=("paper", "coulomb", "rigid"))
    equations.add_argument("--latex", action="store_true")
    equations.set_defaults(handler=cmd_equations)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.handler(args))
    except (ParameterError, SimulationError, FileNotFoundError) as exc:
        _say(f"ddxval: error: {exc}")
        return 2


if __name__ == "__main__":
    sys.exit(main())
