"""The ``ddxval`` command line.

``ddxval run`` simulates and measures (writing the results bundle), then by default checks,
records and reports from that bundle; ``check``, ``record`` and ``report`` do one stage each on a
bundle written earlier, without simulating again. Exit codes: ``EXIT_CODES``.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import os
import sys
import time
from collections.abc import Callable, Sequence
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

from ddxval.compare import simulators
from ddxval.compare.inputs.reading import output_directory
from ddxval.compare.inputs.scenario_file import (
    builtin_scenarios,
    check_scenario_set,
    load_scenario_file,
)
from ddxval.compare.pipeline.run_output import BUNDLE, RECORDING, REPORT, SCREENSHOT
from ddxval.compare.pipeline.tolerances import BUILTIN_TOLERANCES, Tolerances, load_tolerances
from ddxval.compare.simulators import GROUP, HOW_TO_LOAD, SIMULATORS_VARIABLE, registered
from ddxval.errors import ParameterError, SimulationError
from ddxval.forking import start_forked
from ddxval.interrupts import EXIT_INTERRUPTED, INTERRUPTED
from ddxval.scenario import Scenario

if TYPE_CHECKING:
    from ddxval.compare.pipeline.cache import ResultCache

DEFAULT_OUT = Path("out")
SCREENSHOT_SCENARIO = "paper_10_15"
CHECK_NOTE_VALUES = 10_000
"""Axis values past which ``ddxval sweep`` says it is trying them (about 1 ms each)."""

EXIT_OK = 0
EXIT_CHECK_FAILED = 1
EXIT_USAGE = 2
EXIT_INPUT = 3
EXIT_SIMULATION_FAILED = 4
EXIT_CODES = {
    EXIT_OK: "every check passed",
    EXIT_CHECK_FAILED: "a physics or regression check failed",
    EXIT_USAGE: "the command line is wrong (argparse's usage error)",
    EXIT_INPUT: "an input is wrong: a file missing, unreadable or invalid (a damaged bundle "
    "too), a value out of range, an output place that cannot be written",
    EXIT_SIMULATION_FAILED: "a simulator failed on a scenario (recorded; the rest ran)",
    EXIT_INTERRUPTED: "interrupted (Ctrl-C): what was complete is kept, nothing half-written",
}


def _say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _version() -> str:
    try:
        return metadata.version("ddxval")
    except metadata.PackageNotFoundError:
        return "unknown"


def _select(files: Sequence[str], names: Sequence[str]) -> list[Scenario]:
    """Scenarios from files (or the built-in suite), optionally only those named."""
    pool: list[Scenario] = []
    for file in files:
        pool += load_scenario_file(file)
    if files:
        check_scenario_set(pool, ", ".join(files))
    else:
        pool = builtin_scenarios()
    if not names:
        return pool
    by_name = {s.name: s for s in pool}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise ParameterError("--scenario", unknown[0], "one of " + ", ".join(by_name))
    return [by_name[n] for n in names]


def _tolerances(arguments: list[str] | None, scenarios: Sequence[Scenario]) -> list[Tolerances]:
    """The regression bands of ``--tolerances`` (default: the built-in ones), one file per
    simulator, each of a loaded simulator."""
    known = {s.name for s in builtin_scenarios()} | {s.name for s in scenarios}
    chosen: list[Tolerances] = []
    for argument in arguments or ["builtin"]:
        if argument == "none":
            continue
        path = BUILTIN_TOLERANCES if argument == "builtin" else Path(argument)
        bands = load_tolerances(path, scenario_names=known)
        if bands.simulator not in registered():
            raise ParameterError("simulator", bands.simulator, HOW_TO_LOAD, bands.source)
        twice = [b.source for b in chosen if b.simulator == bands.simulator]
        if twice:
            allowed = f"one file per simulator ({bands.simulator} is bound by {twice[0]} too)"
            raise ParameterError("--tolerances", argument, allowed)
        chosen.append(bands)
    return chosen


def _exit_code(result: object) -> int:
    checks = result.checks  # type: ignore[attr-defined]
    if any(c.kind == "run" and not c.passed for c in checks):
        return EXIT_SIMULATION_FAILED
    return EXIT_CHECK_FAILED if any(not c.passed for c in checks) else EXIT_OK


def _check_and_say(result: object, tolerances: list[Tolerances]) -> object:
    from ddxval.compare.pipeline.checks import check, coverage_line

    names = [item.scenario.name for item in result.scenarios]  # type: ignore[attr-defined]
    for bands in tolerances:
        for item in result.scenarios:  # type: ignore[attr-defined]
            if not bands.applies_to(item.scenario):
                _say(f"note: scenario {item.scenario.name!r} is not the one {bands.source} "
                     "measured under that name (its content differs): none of its regression "
                     "bands apply")  # fmt: skip
        not_applicable = {
            item.scenario.name: item.comparisons[bands.simulator].not_applicable
            for item in result.scenarios  # type: ignore[attr-defined]
            if bands.simulator in item.comparisons
        }
        uncovered = bands.unbounded(names, not_applicable)
        if uncovered:
            count = sum(map(len, uncovered.values()))
            _say(f"note: {count} metrics of {len(uncovered)} scenarios have no band in "
                 f"{bands.source} (regression checks cover what was measured)")  # fmt: skip
    checked = dataclasses.replace(result, checks=check(result, tolerances))  # type: ignore[type-var]
    failed = checked.failed_checks
    for item in failed:
        _say(f"FAIL [{item.kind}] {item.scenario}: {item.message}")
    _say(f"checks: {len(checked.checks) - len(failed)} of {len(checked.checks)} passed "
         f"({coverage_line(checked)})")  # fmt: skip
    return checked


GC_THRESHOLDS = (50_000, 20, 20)
"""``gc.set_threshold``'s three thresholds for a process that simulates (``process_settings``):
allocations before a young collection, young collections before a middle one, middle before a
full one (Python's defaults: 700, 10, 10)."""


def process_settings() -> None:
    """The process-wide settings of a command that simulates and of each sweep worker, made by
    the application, never by the library on import:

    - MuJoCo's warnings are not printed (``quiet_mujoco_warnings``): each one is reported as
      its scenario's (or point's) failure;
    - numpy's and scipy's BLAS run on one thread each (``threadpoolctl``). Their products here
      are of matrices with at most a few hundred entries, where OpenBLAS' worker threads cost
      more than they give: they spin waiting for work on the cores that MuJoCo's rollout
      threads and the reference's solves need. One closed-form prediction of a 20 s path took
      122 ms with them and 16 ms without (``benchmarks/bench_run.py`` has the whole run);
    - Python's cyclic garbage collector runs after ``GC_THRESHOLDS``' allocations rather than
      its default 700: the reference's derivations build expression graphs of some hundred
      thousand objects, and each full collection walked them all again (five of them took a
      third of a second of a user robot's budget, ``benchmarks/bench_robot.py``). Almost
      everything here is freed by reference counting; only cycles wait longer.
    """
    gc.set_threshold(*GC_THRESHOLDS)
    import numpy  # noqa: F401  (both BLAS libraries loaded, so that the limit reaches them)
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_limits

    from ddxval.mjcf.simulate import quiet_mujoco_warnings

    quiet_mujoco_warnings()
    threadpool_limits(limits=1, user_api="blas")


def _cache(args: argparse.Namespace, computed_by: str) -> ResultCache | None:
    """The result cache of ``--cache`` / ``--cache-size`` (default: the user's cache directory,
    ``DDXVAL_CACHE_DIR``), None with ``--no-cache``. A default place that cannot be made is
    noted and the run goes on without a cache; a ``--cache`` that cannot is refused."""
    from ddxval.compare.pipeline.cache import (
        ENTRIES,
        ResultCache,
        default_directory,
        default_max_bytes,
        parse_size,
    )

    if args.no_cache:
        return None
    size = parse_size(args.cache_size) if args.cache_size else default_max_bytes()
    directory = Path(args.cache) if args.cache else default_directory()
    try:
        (directory / ENTRIES).mkdir(parents=True, exist_ok=True)
    except OSError as error:
        if args.cache:
            allowed = f"a directory this user can write ({error.strerror or error})"
            raise ParameterError("--cache", args.cache, allowed) from error
        _say(f"note: no result cache ({directory}: {error.strerror or error})")
        return None
    return ResultCache(directory, size, computed_by)


def cmd_run(args: argparse.Namespace) -> int:
    from ddxval.compare.pipeline.bundle import (
        new_bundle_id,
        with_bundle_id,
        write_bundle,
        write_checks,
    )
    from ddxval.compare.pipeline.results import CACHE_INFO
    from ddxval.compare.pipeline.run_output import staged_output
    from ddxval.compare.pipeline.suite import run_suite

    process_settings()
    scenarios = _select(args.file, args.scenario)
    tolerances = _tolerances(args.tolerances, scenarios)
    out = output_directory(args.out, "--out")
    bundle_id = new_bundle_id()
    cache = _cache(args, f"ddxval run, bundle {bundle_id}")
    with staged_output(out) as stage:
        _say(f"ddxval {_version()}: {len(scenarios)} scenarios")
        start = time.perf_counter()
        result = run_suite(scenarios, uncertainty=not args.no_uncertainty,
                           budgets=not args.no_budget, progress=_say, cache=cache)  # fmt: skip
        _say(f"result cache: {result.info[CACHE_INFO]}")
        result = with_bundle_id(result, bundle_id)
        # The recording (and the screenshot) in a forked process while the bundle, the checks
        # and the report's figures are written here: speed only, the same files either way.
        recorded = start_forked(_recorder(args, result, stage, [s.name for s in scenarios],
                                          cache), "recording")  # fmt: skip
        bundle = write_bundle(result, stage / BUNDLE)
        result = _check_and_say(result, tolerances)
        write_checks(bundle, result)
        if not args.no_report:
            _report(result, stage / REPORT, lambda: recorded()[1], bundle, say=False,
                    cache=cache)  # fmt: skip
        recording, shot, note = recorded()
        if note:
            _say(note)
    _say(f"bundle: {out / BUNDLE} (id {result.info['bundle id']})")  # type: ignore[attr-defined]
    if recording is not None:
        _say(f"recording: {out / RECORDING}")
    if shot is not None:
        _say(f"screenshot: {out / SCREENSHOT}")
    if not args.no_report:
        _say(f"report: {out / REPORT / 'report.md'}")
    _say(f"{time.perf_counter() - start:.1f} s")
    return _exit_code(result)


Recorded = tuple[Path | None, Path | None, str]
"""The recording, the screenshot (None where not made) and a note for the user ("" if none)."""


def _recorder(
    args: argparse.Namespace, result: object, stage: Path, names: Sequence[str],
    cache: ResultCache | None,
) -> Callable[[], Recorded]:
    """The recording, then the viewer's screenshot of it, as one call (``Recorded``)."""

    def record_and_shoot() -> Recorded:
        if args.no_recording:
            return None, None, ""
        from ddxval.compare.outputs.rerun_log import write_recording

        recording = write_recording(result, stage / RECORDING, cache=cache)  # type: ignore[arg-type]
        if args.no_report or not args.screenshot:
            return recording, None, ""
        return recording, *_screenshot(recording, stage / SCREENSHOT, names)

    return record_and_shoot


def _report(
    result: object,
    out: Path,
    shot: Path | Callable[[], Path | None] | None,
    bundle: Path,
    say: bool = True,
    cache: ResultCache | None = None,
) -> None:
    from ddxval.compare.outputs.findings import findings
    from ddxval.compare.outputs.report import write_report

    report = write_report(result, out, findings=findings(result), screenshot=shot,  # type: ignore[arg-type]
                          bundle=bundle, cache=cache)  # fmt: skip
    if say:
        _say(f"report: {report}")


def _screenshot(recording: Path, png: Path, names: Sequence[str]) -> tuple[Path | None, str]:
    """The viewer's screenshot of ``recording``, or None and a note saying why there is none."""
    from ddxval.compare.outputs.viewer import ViewerUnavailableError, screenshot

    scenario = SCREENSHOT_SCENARIO if SCREENSHOT_SCENARIO in names else names[0]
    try:
        screenshot(recording, png, scenario=scenario)
    except (ViewerUnavailableError, TimeoutError) as exc:
        return None, f"note: no viewer screenshot ({exc}); the report goes without it"
    except Exception as exc:  # a picture of the recording must not cost the run its results
        return None, (f"note: no viewer screenshot ({type(exc).__name__}: {exc}); the report "
                      "goes without it")  # fmt: skip
    return png, ""


def bundle_path(argument: str) -> Path:
    """The bundle a command names: a bundle directory, or the output directory of ``ddxval
    run`` that holds one (``bundle/``)."""
    from ddxval.compare.pipeline.bundle import RESULTS

    path = Path(argument)
    if not (path / RESULTS).exists() and (path / BUNDLE / RESULTS).is_file():
        return path / BUNDLE
    return path


def _bundle(path: Path) -> object:
    from ddxval.compare.pipeline.bundle import read_bundle

    return read_bundle(path)


def cmd_check(args: argparse.Namespace) -> int:
    from ddxval.compare.pipeline.bundle import write_checks

    bundle = bundle_path(args.bundle)
    result = _bundle(bundle)
    scenarios = [item.scenario for item in result.scenarios]  # type: ignore[attr-defined]
    result = _check_and_say(result, _tolerances(args.tolerances, scenarios))
    write_checks(bundle, result)
    return _exit_code(result)


def cmd_report(args: argparse.Namespace) -> int:
    bundle = bundle_path(args.bundle)
    result = _bundle(bundle)
    out = Path(args.out) if args.out else bundle.parent / REPORT
    output_directory(out.parent, "--out")
    shot = Path(args.screenshot) if args.screenshot else None
    if shot is not None and not shot.is_file():
        raise ParameterError("--screenshot", str(shot), "an existing PNG file")
    _report(result, out, shot, bundle)
    return EXIT_OK


def cmd_record(args: argparse.Namespace) -> int:
    from ddxval.compare.outputs.rerun_log import write_recording

    bundle = bundle_path(args.bundle)
    result = _bundle(bundle)
    out = Path(args.out) if args.out else bundle.parent / RECORDING
    if out.is_dir():
        raise ParameterError("--out", str(out), "a .rrd file path (this is a directory)")
    output_directory(out.parent, "--out")
    _say(f"recording: {write_recording(result, out)}")  # type: ignore[arg-type]
    return EXIT_OK


def cmd_tolerances(args: argparse.Namespace) -> int:
    from ddxval.compare.pipeline.measure import measured_tolerances, write_measured_tolerances

    result = _bundle(bundle_path(args.measure))
    if args.out:
        out = Path(args.out)
        if out.is_dir():
            raise ParameterError("--out", str(out), "a .toml file path (this is a directory)")
        _say(f"tolerances: {write_measured_tolerances(result, out, args.simulator)}")  # type: ignore[arg-type]
    else:
        print(measured_tolerances(result, args.simulator))  # type: ignore[arg-type]
    return EXIT_OK


def cmd_list(args: argparse.Namespace) -> int:
    from ddxval.reference.simulator import reference_options

    for scenario in _select(args.file, ()):
        law = reference_options(scenario).contact_law
        budget = scenario.budget or "-"
        print(f"{scenario.name:24s} {scenario.duration_s:5.1f} s  {law:8s} budget {budget:6s} "
              f"{scenario.description}")  # fmt: skip
    return EXIT_OK


def cmd_view(args: argparse.Namespace) -> int:
    from ddxval.compare.outputs.viewer import open_viewer, screenshot

    recording = Path(args.recording)
    if not recording.is_file():
        raise ParameterError("recording", str(recording), "an existing .rrd (run `ddxval run`)")
    if args.screenshot:
        screenshot(recording, Path(args.screenshot), scenario=args.scenario, time_s=args.time)
        _say(f"screenshot: {args.screenshot}")
    else:
        open_viewer(recording)
    return EXIT_OK


def cmd_figures(args: argparse.Namespace) -> int:
    from ddxval.reference.paper_figures import (
        write_cone_robot_drawing,
        write_normal_robot_drawing,
        write_paper_figures,
        write_robot_drawing,
        write_soft_robot_drawing,
    )

    out = output_directory(args.out, "--out")
    for path in [
        *write_paper_figures(out),
        write_robot_drawing(out),
        write_soft_robot_drawing(out),
        write_cone_robot_drawing(out),
        write_normal_robot_drawing(out),
    ]:
        print(path)
    return EXIT_OK


def cmd_equations(args: argparse.Namespace) -> int:
    from ddxval.reference.robot import GraphStructure, robot_model

    eq = robot_model(GraphStructure(args.contact_law)).equations
    print(eq.to_latex() if args.latex else eq.to_text())
    return EXIT_OK


def cmd_export_mjcf(args: argparse.Namespace) -> int:
    from ddxval.files import write_bytes_atomically
    from ddxval.mjcf.build import export_xml
    from ddxval.mjcf.simulate import mujoco_options
    from ddxval.mjcf.user_model import export_robot_xml

    (scenario,) = _select(args.file, [args.scenario])
    if scenario.robot is not None:
        xml = export_robot_xml(scenario.robot, mujoco_options(scenario))
    else:
        xml = export_xml(scenario.parameters, mujoco_options(scenario))
    if args.out is None:
        print(xml)
        return EXIT_OK
    out = Path(args.out)
    if out.is_dir():
        raise ParameterError("--out", str(out), "an .xml file path (this is a directory)")
    output_directory(out.parent, "--out")
    _say(f"mjcf: {write_bytes_atomically(out, xml.encode())}")
    _say(f"open it with: python -m mujoco.viewer --mjcf={out}")
    return EXIT_OK


def cmd_import_mjcf(args: argparse.Namespace) -> int:
    from ddxval.compare.inputs.robot_toml import robot_toml
    from ddxval.files import write_bytes_atomically
    from ddxval.mjcf.importer import import_mjcf

    source = Path(args.mjcf)
    out = Path(args.out) if args.out else Path(source.stem + ".toml")
    if out.is_dir():
        raise ParameterError("--out", str(out), "a .toml file path (this is a directory)")
    if out.resolve() == source.resolve():
        raise ParameterError("--out", str(out), "another file than the MJCF it reads")
    output_directory(out.parent, "--out")
    imported = import_mjcf(source)
    for line in imported.summary:
        print(line)
    text = robot_toml(imported.robot, imported.sources)
    _say(f"robot file: {write_bytes_atomically(out, text.encode())}")
    return EXIT_OK


def cmd_sweep(args: argparse.Namespace) -> int:
    from ddxval.compare.sweeps.run import run_sweep, sweep_status
    from ddxval.compare.sweeps.spec import check_axis_values, duration_text, read_sweep
    from ddxval.compare.sweeps.store import SweepStore

    process_settings()
    if args.workers is not None and args.workers < 1:
        raise ParameterError("--workers", args.workers, "an integer >= 1")
    if args.max_points < 1:
        raise ParameterError("--max-points", args.max_points, "an integer >= 1")
    spec = read_sweep(args.spec, max_points=args.max_points)
    cores = 1 if args.local else args.workers or os.cpu_count() or 1
    estimate = duration_text(spec.estimated_core_seconds() / cores)
    unit = ("core" if args.local else "worker") + ("s" if cores > 1 else "")
    start_up = "" if args.local else " plus their start-up"  # imports, models: seconds
    _say(f"sweep {spec.name}: {spec.size} points ({spec.shape}), roughly {estimate} of "
         f"simulation on {cores} {unit}{start_up}, if none is done yet")  # fmt: skip
    values = sum(len(a.values) for a in spec.grid)
    if values > CHECK_NOTE_VALUES:
        _say(f"checking {values} axis values on the base scenario")
    check_axis_values(spec)
    out = Path(args.out or DEFAULT_OUT / "sweeps" / spec.name)
    if not args.status:
        output_directory(out, "--out")
    store = SweepStore(out)
    if not args.status:
        _say(f"ddxval {_version()}: sweep {spec.name} into {out}")
        outcome = run_sweep(spec, store, local=args.local, workers=args.workers,
                            scheduler=args.scheduler, worker_setup=process_settings,
                            cache=_cache(args, f"ddxval sweep {spec.name}"))  # fmt: skip
        _say(outcome.summary())
        if store.files() and not args.no_report:
            from ddxval.compare.sweeps.report import write_sweep_report

            _say(f"report: {write_sweep_report(spec, store, out / REPORT)}")
        if store.files() and not args.no_recording:
            from ddxval.compare.sweeps.recording import write_sweep_recording

            _say(f"recording: {write_sweep_recording(spec, store, out / 'sweep.rrd')}")
    status = sweep_status(spec, store)
    print(f"sweep {spec.name}: {status.summary()}")
    if args.status:
        return EXIT_OK
    complete = status.done == status.total and not status.failed
    return EXIT_OK if complete else EXIT_SIMULATION_FAILED


Subcommands = argparse._SubParsersAction  # type: ignore[type-arg]
"""What ``add_subparsers`` returns: the commands are added to it."""


def build_parser() -> argparse.ArgumentParser:
    """The command line: one subcommand per job, each added by its own function."""
    codes = "; ".join(f"{code}: {meaning}" for code, meaning in EXIT_CODES.items())
    parser = argparse.ArgumentParser(
        prog="ddxval",
        description="Cross-validate a differential-drive robot: bond-graph reference vs MuJoCo.",
        epilog=f"Exit codes: {codes}.",
    )
    parser.add_argument("--version", action="version", version=f"ddxval {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (_add_run, _add_bundle_commands, _add_scenario_commands, _add_reference_commands,
                _add_sweep):  # fmt: skip
        add(sub)
    return parser


BUNDLE_HELP = ("a results bundle, or the output directory of `ddxval run` that holds one "
               f"(default: {DEFAULT_OUT / BUNDLE})")
TOLERANCES_HELP = ("regression bands: a tolerance TOML file (its `simulator` key says whose), "
                   "'builtin' (the built-in suite's, the default) or 'none'; repeatable, one "
                   "file per simulator")


def _loading() -> argparse.ArgumentParser:
    """The ``--simulator`` option of the commands that run or read simulators' results."""
    parent = argparse.ArgumentParser(add_help=False)
    parent.add_argument(
        "--simulator", action="append", default=[], metavar="SPEC",
        help=f"load a simulator: module:attribute, or the name of an installed entry point of "
        f"{GROUP} (repeatable; also {SIMULATORS_VARIABLE})",
    )  # fmt: skip
    return parent


def _caching() -> argparse.ArgumentParser:
    """The result cache's options of the commands that simulate."""
    from ddxval.compare.pipeline.cache import DIRECTORY_VARIABLE, SIZE_VARIABLE

    parent = argparse.ArgumentParser(add_help=False)
    where = parent.add_mutually_exclusive_group()
    where.add_argument("--cache", metavar="DIR",
                       help="the result cache's directory (default: the user's cache directory, "
                       f"e.g. ~/.cache/ddxval; also {DIRECTORY_VARIABLE})")  # fmt: skip
    where.add_argument("--no-cache", action="store_true",
                       help="compute everything, and keep nothing in the result cache")  # fmt: skip
    parent.add_argument("--cache-size", metavar="SIZE",
                        help="the cache's bound, least recently used entries evicted first "
                        f"(e.g. 500MB, 5GiB; default 2GiB; also {SIZE_VARIABLE})")  # fmt: skip
    return parent


def _add_run(sub: Subcommands) -> None:
    """``run``: simulate, check, record and report."""
    run = sub.add_parser("run", help="simulate, check, record and report (default: built-in suite)",
                         parents=[_loading(), _caching()])
    run.add_argument("--out", default=str(DEFAULT_OUT), help="output directory (default: out)")
    run.add_argument("--file", action="append", default=[], help="a scenario TOML file")
    run.add_argument("--scenario", action="append", default=[], help="only this scenario")
    run.add_argument("--tolerances", action="append", metavar="F|builtin|none",
                     help=TOLERANCES_HELP)  # fmt: skip
    run.add_argument("--no-recording", action="store_true", help="skip the Rerun recording")
    run.add_argument("--screenshot", action=argparse.BooleanOptionalAction, default=False,
                     help=f"also render the viewer headless to {SCREENSHOT} for the report "
                     "(needs a Vulkan driver; slow where it renders in software)")  # fmt: skip
    run.add_argument("--no-report", action="store_true", help="skip the report")
    run.add_argument(
        "--no-uncertainty",
        action="store_true",
        help="skip the runs that estimate numerical uncertainty (and budgets)",
    )
    run.add_argument("--no-budget", action="store_true", help="skip the error budgets")
    run.set_defaults(handler=cmd_run)


def _add_bundle_commands(sub: Subcommands) -> None:
    """``check``, ``report``, ``record`` and ``tolerances``: work on a results bundle."""
    check = sub.add_parser("check", help="check a results bundle (exit code)",
                           parents=[_loading()])
    check.add_argument("bundle", nargs="?", default=str(DEFAULT_OUT / BUNDLE), help=BUNDLE_HELP)
    check.add_argument("--tolerances", action="append", metavar="F|builtin|none",
                       help=TOLERANCES_HELP)  # fmt: skip
    check.set_defaults(handler=cmd_check)

    report = sub.add_parser("report", help="write the report of a results bundle",
                            parents=[_loading()])
    report.add_argument("bundle", nargs="?", default=str(DEFAULT_OUT / BUNDLE), help=BUNDLE_HELP)
    report.add_argument("--out", help="report directory (default: beside the bundle)")
    report.add_argument("--screenshot", help="a viewer screenshot PNG to include")
    report.set_defaults(handler=cmd_report)

    record = sub.add_parser("record", help="write the Rerun recording of a results bundle",
                            parents=[_loading()])
    record.add_argument("bundle", nargs="?", default=str(DEFAULT_OUT / BUNDLE), help=BUNDLE_HELP)
    record.add_argument("--out", help=f"recording file (default: {RECORDING} beside the bundle)")
    record.set_defaults(handler=cmd_record)

    tolerances = sub.add_parser("tolerances", help="measure regression bands from a bundle")
    tolerances.add_argument("--measure", required=True, metavar="BUNDLE", help=BUNDLE_HELP)
    tolerances.add_argument("--out", help="tolerance file to write (default: print)")
    tolerances.add_argument("--simulator", default="mujoco", help="the comparison to bound")
    tolerances.set_defaults(handler=cmd_tolerances)


def _add_scenario_commands(sub: Subcommands) -> None:
    """``list``, ``view`` and ``export-mjcf``: look at scenarios and recordings."""
    listing = sub.add_parser("list", help="list scenarios")
    listing.add_argument("--file", action="append", default=[], help="a scenario TOML file")
    listing.set_defaults(handler=cmd_list)

    view = sub.add_parser("view", help="open the recording in the Rerun viewer")
    view.add_argument("recording", nargs="?", default=str(DEFAULT_OUT / RECORDING))
    view.add_argument("--screenshot", metavar="PNG", help="render headless to a PNG instead")
    view.add_argument("--scenario", help="the scenario tab to show")
    view.add_argument("--time", type=float, default=None, help="sim_time to pause at, s")
    view.set_defaults(handler=cmd_view)


    export = sub.add_parser("export-mjcf", help="write the exact MJCF the twin runs")
    export.add_argument("scenario", help="a scenario name (built-in, or of --file)")
    export.add_argument("--file", action="append", default=[], help="a scenario TOML file")
    export.add_argument("--out", help="the .xml file to write (default: print)")
    export.set_defaults(handler=cmd_export_mjcf)

    imported = sub.add_parser("import-mjcf", help="read a two-wheel differential-drive MJCF "
                              "into a robot file")  # fmt: skip
    imported.add_argument("mjcf", help="the MJCF file (compiled by MuJoCo: includes and default "
                          "classes resolved)")  # fmt: skip
    imported.add_argument("--out", help="the robot file to write (default: the MJCF's name "
                          "with .toml, in the current directory)")  # fmt: skip
    imported.set_defaults(handler=cmd_import_mjcf)


def _add_reference_commands(sub: Subcommands) -> None:
    """``figures`` and ``equations``: the reference model alone."""
    from ddxval.reference.options import CONTACT_LAWS

    figures = sub.add_parser("figures", help="the paper's Figs. 2, 4-6 from the reference model, "
                             "and the soft-contact robot's bond graph")  # fmt: skip
    figures.add_argument("--out", default=str(DEFAULT_OUT / "paper_figures"))
    figures.set_defaults(handler=cmd_figures)

    equations = sub.add_parser("equations", help="print the reference model's state equations")
    equations.add_argument("--contact-law", default="paper", choices=CONTACT_LAWS)
    equations.add_argument("--latex", action="store_true")
    equations.set_defaults(handler=cmd_equations)


def _add_sweep(sub: Subcommands) -> None:
    """``sweep``: run a sweep file."""
    from ddxval.compare.sweeps.spec import DEFAULT_MAX_POINTS

    sweep = sub.add_parser("sweep", help="run a sweep file: agreement maps over many scenarios",
                           parents=[_loading(), _caching()])
    sweep.add_argument("spec", help="a sweep TOML file (e.g. compare/sweeps/voltage_friction.toml)")
    sweep.add_argument("--out", help="sweep directory (default: out/sweeps/<name>)")
    sweep.add_argument(
        "--status", action="store_true", help="say how far the sweep is, run nothing"
    )
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="LocalCluster worker processes (default: cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler to use")
    where.add_argument("--local", action="store_true", help="run in this process, without Dask")
    sweep.add_argument(
        "--max-points", type=int, default=DEFAULT_MAX_POINTS, metavar="N",
        help=f"refuse a design of more points (default {DEFAULT_MAX_POINTS})",
    )  # fmt: skip
    sweep.add_argument("--no-report", action="store_true", help="skip the report")
    sweep.add_argument("--no-recording", action="store_true", help="skip the Rerun recording")
    sweep.set_defaults(handler=cmd_sweep)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (default: this process's); the exit code (``EXIT_CODES``).
    The ``ddxval`` executable enters through ``ddxval.compare.__main__``, which takes over
    Ctrl-C before this module is imported."""
    try:
        args = build_parser().parse_args(argv)
        specs = getattr(args, "simulator", []) if args.command != "tolerances" else []
        for spec in specs:
            simulators.load(spec)
        simulators.export_to_environment(specs)  # for the processes it starts (Dask workers)
        return int(args.handler(args))
    except ParameterError as exc:
        _say(f"ddxval: error: {exc}")
        return EXIT_INPUT
    except SimulationError as exc:
        _say(f"ddxval: simulation failed: {exc}")
        return EXIT_SIMULATION_FAILED
    except OSError as exc:
        _say(f"ddxval: error: {exc.filename or ''}: {exc.strerror or exc}")
        return EXIT_INPUT
    except KeyboardInterrupt:
        _say(INTERRUPTED)
        return EXIT_INTERRUPTED


# python -m ddxval.compare.cli; the entry point, python -m ddxval.compare, also takes Ctrl-C over
# before this module's imports
if __name__ == "__main__":
    sys.exit(main())
