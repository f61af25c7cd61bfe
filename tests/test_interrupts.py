"""Ctrl-C at any moment of ``ddxval sweep`` and ``ddxval run`` (SIGINT to the command's whole
process group, as a terminal sends it): exit 130, one line, no traceback from the command or
any process it started, what is complete kept, nothing half-written, the workers gone. Each test
waits for the state it interrupts (the command importing its modules, a worker process
starting, a chunk written, the report's drawing processes forked), never for a time."""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import psutil
import pytest

from ddxval.compare.cli import EXIT_OK, main
from ddxval.compare.outputs.report import draw_all
from ddxval.compare.sweeps import cluster
from ddxval.compare.sweeps.store import SweepStore
from ddxval.interrupts import EXIT_INTERRUPTED, INTERRUPTED, sigint_held

COMMAND = [sys.executable, "-m", "ddxval.compare"]
"""The command as the tests start it (``ddxval``'s entry point, ``ddxval.compare.__main__``)."""
GUARD_S = 300.0
"""How long a test waits for a state before it fails (a hung command, not a speed check)."""

# 20 s points (about 0.3 s of work each), one per chunk: the 40 take several seconds on two
# workers, so a Ctrl-C sent as the first chunk is written finds the sweep mid-way.
SWEEP = """
[sweep]
name = "sig"
chunk_size = 1

[base]
name = "base"
duration_s = 20.0
left_voltage = { type = "constant", voltage_V = 10.0 }
right_voltage = { type = "constant", voltage_V = 15.0 }

[grid]
U1_V = { from = 0.0, to = 15.0, steps = 40 }
"""
SCENARIOS = "".join(f"""
[[scenario]]
name = "fast{i}"
duration_s = 0.5
left_voltage = {{ type = "constant", voltage_V = 10.0 }}
right_voltage = {{ type = "constant", voltage_V = 15.0 }}
reference = {{ contact_law = "coulomb" }}
""" for i in range(3))  # fmt: skip
"""Three scenarios: their figures are drawn on forked processes (one figure is drawn here)."""
RUN = ["run", "--tolerances", "none", "--no-screenshot", "--no-budget", "--no-uncertainty"]
SWEEP_ARGS = ["--workers", "2", "--no-report", "--no-recording"]


def _start(arguments: list[str], **options: object) -> subprocess.Popen[str]:
    """The command in a session of its own: its process group is the command and every process
    it starts, as a terminal's foreground group is."""
    return subprocess.Popen([*COMMAND, *arguments], stderr=subprocess.PIPE, text=True,
                            start_new_session=True, **options)  # type: ignore[call-overload]  # fmt: skip


def _wait_for(condition: Callable[[], bool], what: str, process: subprocess.Popen[str]) -> None:
    """Poll ``condition`` until it holds; fail if the command ends first or in ``GUARD_S``."""
    deadline = time.monotonic() + GUARD_S
    while not condition():
        if process.poll() is not None:
            _, err = process.communicate()
            pytest.fail(f"the command ended (exit {process.returncode}) before {what}:\n{err}")
        if time.monotonic() > deadline:
            process.kill()
            pytest.fail(f"no {what} within {GUARD_S} s")
        time.sleep(0.02)


def _children(process: subprocess.Popen[str]) -> list[psutil.Process]:
    try:
        return psutil.Process(process.pid).children()
    except psutil.NoSuchProcess:
        return []


def _cmdline(child: psutil.Process) -> str:
    try:
        return " ".join(child.cmdline())
    except psutil.Error:  # gone, or a zombie
        return ""


def _tcp(child: psutil.Process) -> list[object]:
    try:
        return list(child.net_connections(kind="tcp"))
    except psutil.Error:
        return []


def _alive(child: psutil.Process) -> bool:
    try:
        return child.is_running() and child.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def _interrupt(process: subprocess.Popen[str]) -> tuple[str, dict[psutil.Process, str]]:
    """Ctrl-C to the command's process group; its stderr once it exits, and every process it
    had started meanwhile (seen while it ran) with its command line."""
    seen: dict[psutil.Process, str] = {}

    def look() -> None:
        seen.update((c, _cmdline(c)) for c in _children(process) if c not in seen)

    look()
    os.killpg(process.pid, signal.SIGINT)
    while process.poll() is None:
        look()
        time.sleep(0.02)
    _, err = process.communicate()
    return err, seen


def _assert_stopped_cleanly(process: subprocess.Popen[str], err: str,
                            children: dict[psutil.Process, str]) -> None:  # fmt: skip
    assert process.returncode == EXIT_INTERRUPTED, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert err.strip().splitlines()[-1] == INTERRUPTED, err
    # every process it started ended before it did (closed, not left to notice it is gone),
    # except multiprocessing's resource tracker, which ends once every other process has
    tracker = [c for c, line in children.items() if "resource_tracker" in line]
    running = [line for c, line in children.items() if c not in tracker and _alive(c)]
    assert not running, running
    _, alive = psutil.wait_procs(tracker, timeout=GUARD_S)
    assert not alive


def _sweep_spec(tmp_path: Path) -> Path:
    spec = tmp_path / "sig.toml"
    spec.write_text(SWEEP)
    return spec


# The hook a test puts in front of the command's own imports: the first import of numpy (the
# first of the command's heavy imports) says so on stdout and waits for a line on stdin.
HOLD_AT_NUMPY = """
import runpy, sys
from importlib.abc import MetaPathFinder

class HoldAtNumpy(MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "numpy":
            sys.meta_path.remove(self)
            print("importing numpy", flush=True)
            sys.stdin.readline()
        return None

sys.meta_path.insert(0, HoldAtNumpy())
script = sys.argv[1]
sys.argv = sys.argv[1:]
runpy.run_path(script, run_name="__main__")
"""


@pytest.mark.parametrize("command", ["sweep", "run"])
def test_ctrl_c_while_the_command_imports_its_modules_exits_130_in_one_line(
    tmp_path: Path, command: str
) -> None:
    # The installed ``ddxval`` executable itself, run as it is (its few lines import the entry
    # point and call it), held in the middle of its imports while the Ctrl-C is sent.
    script = Path(sys.executable).with_name("ddxval")
    assert script.is_file(), "the ddxval executable is not installed beside this Python"
    out = tmp_path / "out"
    if command == "sweep":
        arguments = ["sweep", str(_sweep_spec(tmp_path)), "--out", str(out), *SWEEP_ARGS]
    else:
        (tmp_path / "fast.toml").write_text(SCENARIOS)
        arguments = [*RUN, "--file", str(tmp_path / "fast.toml"), "--out", str(out)]
    process = subprocess.Popen(
        [sys.executable, "-c", HOLD_AT_NUMPY, str(script), *arguments],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
    )  # fmt: skip
    assert process.stdout is not None and process.stdout.readline() == "importing numpy\n"
    os.killpg(process.pid, signal.SIGINT)
    _, err = process.communicate("go on\n")
    assert process.returncode == EXIT_INTERRUPTED, err
    assert err.strip() == INTERRUPTED  # the only line: nothing ran
    assert not out.exists()


def test_ctrl_c_while_the_workers_start_stops_the_sweep_with_exit_130(tmp_path: Path) -> None:
    out = tmp_path / "out"
    process = _start(["sweep", str(_sweep_spec(tmp_path)), "--out", str(out), *SWEEP_ARGS])

    def a_worker_starts() -> bool:  # a worker process not yet connected to the scheduler
        return any("spawn_main" in _cmdline(child) and not _tcp(child)
                   for child in _children(process))  # fmt: skip

    _wait_for(a_worker_starts, "a worker process of its LocalCluster starting", process)
    err, children = _interrupt(process)
    _assert_stopped_cleanly(process, err, children)
    assert not list((out / "points").glob("*"))  # stopped before its first chunk


def test_ctrl_c_to_the_process_group_of_a_dask_sweep_exits_130_without_tracebacks(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec, out = _sweep_spec(tmp_path), tmp_path / "out"
    process = _start(["sweep", str(spec), "--out", str(out), *SWEEP_ARGS])
    _wait_for(lambda: bool(list((out / "points").glob("chunk-*"))), "a chunk written", process)
    err, children = _interrupt(process)
    _assert_stopped_cleanly(process, err, children)
    assert any("spawn_main" in line for line in children.values()), "no worker was seen"
    done = len(SweepStore(out).read())  # every chunk file whole and readable
    assert 1 <= done < 40
    assert not list((out / "points").glob(".*"))  # no temporary file left behind
    # what finished is kept: the next run resumes from there
    assert main(["sweep", str(spec), "--status", "--out", str(out)]) == EXIT_OK
    assert f"{done} of 40 points done (0 failed), {40 - done} to run" in capsys.readouterr().out


def test_ctrl_c_while_the_report_is_drawn_leaves_nothing_and_no_traceback(
    tmp_path: Path,
) -> None:
    (tmp_path / "fast.toml").write_text(SCENARIOS)
    out = tmp_path / "out"
    process = _start([*RUN, "--file", str(tmp_path / "fast.toml"), "--out", str(out)])
    own = " ".join([*COMMAND, *RUN])

    def drawing() -> bool:  # the report's figures on forked copies of the command
        forks = [c for c in _children(process) if _cmdline(c).startswith(own)]
        return len(forks) >= 2

    _wait_for(drawing, "its report's drawing processes were forked", process)
    err, children = _interrupt(process)
    _assert_stopped_cleanly(process, err, children)
    left = sorted(str(p.relative_to(out)) for p in out.rglob("*"))
    assert left == [".run.lock"], (left, err)  # no bundle, no stage left


def _mask_blocks_sigint() -> bool:
    return signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, set())


def test_sigint_held_delays_a_ctrl_c_to_its_end_and_its_threads_and_processes_keep_it() -> None:
    in_thread: list[bool] = []
    reached_the_end = False
    with pytest.raises(KeyboardInterrupt):
        with sigint_held():
            signal.raise_signal(signal.SIGINT)  # pending, not lost
            thread = threading.Thread(target=lambda: in_thread.append(_mask_blocks_sigint()))
            thread.start()
            thread.join()
            child = subprocess.run([sys.executable, "-c", "import signal; print(signal.SIGINT "
                                    "in signal.pthread_sigmask(signal.SIG_BLOCK, set()))"],
                                   capture_output=True, text=True, check=True)  # fmt: skip
            reached_the_end = True
    assert reached_the_end and in_thread == [True] and child.stdout.strip() == "True"
    assert not _mask_blocks_sigint()  # the thread's own mask is back


def _record_mask(path: Path) -> None:
    path.write_text(str(_mask_blocks_sigint()))


def test_the_reports_drawing_processes_never_see_a_ctrl_c(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A drawing names a function of the plots module; the forked workers inherit this one.
    from ddxval.compare.outputs import plots

    monkeypatch.setattr(plots, "record_mask", _record_mask, raising=False)
    paths = [tmp_path / f"{i}.txt" for i in range(3)]
    draw_all([("record_mask", (path,)) for path in paths], workers=2)
    assert [path.read_text() for path in paths] == ["True"] * 3
    assert not _mask_blocks_sigint()


def _error_record(source: str, filename: str) -> logging.LogRecord:
    """The record tornado logs for an exception raised by ``cancel()`` of ``source``, compiled
    as if it were ``filename``."""
    namespace: dict[str, object] = {}
    exec(compile(source, filename, "exec"), namespace)
    try:
        namespace["cancel"]()  # type: ignore[operator]
    except Exception:
        info = sys.exc_info()
    return logging.LogRecord("tornado.application", logging.ERROR, filename, 1,
                             "Exception in callback", None, info)  # fmt: skip


def test_only_distributeds_cancel_before_its_future_is_dropped_from_the_log() -> None:
    # distributed's utils.sync schedules cancel() when Ctrl-C interrupts its wait; before its
    # coroutine has assigned the future, cancel() reads it unassigned: NameError, logged by
    # tornado with a traceback. That record alone is dropped; the same error elsewhere, or
    # another error from the same function, is kept.
    race = "def cancel():\n    if future is not None:\n        pass\n"
    other = "def cancel():\n    raise ValueError('kept')\n"
    dropped = _error_record(race, "/site-packages/distributed/utils.py")
    assert not cluster._not_a_cancel_before_its_future(dropped)
    assert cluster._not_a_cancel_before_its_future(_error_record(race, "/mine/utils.py"))
    assert cluster._not_a_cancel_before_its_future(
        _error_record(other, "/site-packages/distributed/utils.py"))
    plain = logging.LogRecord("tornado.application", logging.ERROR, "x", 1, "no error", None, None)
    assert cluster._not_a_cancel_before_its_future(plain)
