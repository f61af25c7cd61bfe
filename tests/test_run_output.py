"""The output directory of ``ddxval run`` as a whole: staged and
swapped in, each product naming its bundle, an unwritable place refused before simulating,
and kill -9 at random moments never leaves a directory that passes as complete when it is not,
nor loses the previous bundle (Ctrl-C: ``test_interrupts.py``).
"""

from __future__ import annotations

import json
import os
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rerun.chunk import RrdReader

from ddxval.compare.cli import EXIT_INPUT, EXIT_OK, main
from ddxval.compare.pipeline.bundle import read_bundle
from ddxval.compare.pipeline.results import BUNDLE_ID

FAST = """
[[scenario]]
name = "fast"
duration_s = 0.5
left_voltage = { type = "constant", voltage_V = 10.0 }
right_voltage = { type = "constant", voltage_V = 15.0 }
reference = { contact_law = "coulomb" }
"""
RUN = ["run", "--tolerances", "none", "--no-screenshot", "--no-budget", "--no-uncertainty"]


def _scenarios(tmp_path: Path) -> Path:
    path = tmp_path / "fast.toml"
    path.write_text(FAST)
    return path


def _bundle_id(bundle: Path) -> str:
    return json.loads((bundle / "results.json").read_text())["info"][BUNDLE_ID]


def _report_id(out: Path) -> str | None:
    report = out / "report" / "report.md"
    if not report.exists():
        return None
    found = re.search(r"Made from the bundle `([0-9a-f]+)`", report.read_text())
    assert found, "the report does not name its bundle"
    return found.group(1)


def _recording_id(out: Path) -> str | None:
    rrd = out / "ddxval.rrd"
    if not rrd.exists():
        return None
    reader = RrdReader(rrd)
    for chunk in reader.stream(store=reader.recordings()[0]).to_chunks():
        if chunk.entity_path == "/__properties/bundle":
            return chunk.to_record_batch().column("id").to_pylist()[0][0]
    raise AssertionError("the recording does not name its bundle")


def _consistent(out: Path) -> str:
    """The bundle at ``out`` is whole (check accepts it) and every product names it; its id."""
    assert main(["check", str(out / "bundle"), "--tolerances", "none"]) == EXIT_OK
    read_bundle(out / "bundle")
    bundle_id = _bundle_id(out / "bundle")
    assert _report_id(out) in (None, bundle_id)
    assert _recording_id(out) in (None, bundle_id)
    return bundle_id


def test_a_run_replaces_the_output_directory_as_a_whole(tmp_path: Path) -> None:
    scenarios, out = _scenarios(tmp_path), tmp_path / "out"
    (out / "sweeps").mkdir(parents=True)  # someone else's data in the same place is kept
    assert main([*RUN, "--file", str(scenarios), "--out", str(out)]) == EXIT_OK
    first = _consistent(out)
    assert _report_id(out) == _recording_id(out) == first
    # a run that fails half-way (here: its report) leaves the previous run as it was
    assert main([*RUN, "--file", str(scenarios), "--out", str(out), "--no-report"]) == EXIT_OK
    second = _consistent(out)
    assert second != first and _recording_id(out) == second
    assert not (out / "report").exists()  # the old report is not left beside a new bundle
    assert (out / "sweeps").is_dir() and not list(out.glob(".run-*"))


def test_a_run_that_raises_leaves_the_previous_run_untouched(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scenarios, out = _scenarios(tmp_path), tmp_path / "out"
    assert main([*RUN, "--file", str(scenarios), "--out", str(out)]) == EXIT_OK
    before = _consistent(out)

    def broken(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr("ddxval.compare.outputs.rerun_log.write_recording", broken)
    assert main([*RUN, "--file", str(scenarios), "--out", str(out)]) == 130
    assert _consistent(out) == before and _report_id(out) == before
    assert not list(out.glob(".run-*"))


def test_an_unwritable_output_place_fails_before_simulating(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def no_simulation(*args: object, **kwargs: object) -> None:
        raise AssertionError("simulated before checking the output place")

    monkeypatch.setattr("ddxval.compare.pipeline.suite.run_suite", no_simulation)
    if os.geteuid() == 0:  # root writes anywhere permissions allow nobody: use /proc
        place = Path("/proc/1")
    else:
        place = tmp_path / "locked"
        place.mkdir()
        place.chmod(0o555)
    code = main([*RUN, "--file", str(_scenarios(tmp_path)), "--out", str(place)])
    err = capsys.readouterr().err
    assert code == EXIT_INPUT and err.count("\n") == 1 and "--out" in err


def test_a_killed_run_never_leaves_a_false_complete_bundle_nor_loses_the_previous(
    tmp_path: Path,
) -> None:
    """kill -9 at 10 random moments of a whole run (seeded): after each, ``ddxval check``
    accepts the bundle there, which is the previous one or the new one whole, and the report
    and recording present are made from it."""
    scenarios, out = _scenarios(tmp_path), tmp_path / "out"
    command = [sys.executable, "-m", "ddxval.compare", *RUN, "--file", str(scenarios),
               "--out", str(out)]  # fmt: skip
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True)
    whole_s = time.perf_counter() - start
    previous = _consistent(out)
    rng = random.Random(17)
    for _ in range(10):
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.0, 1.1 * whole_s))
        process.send_signal(signal.SIGKILL)
        process.wait()
        now = _consistent(out)  # the previous bundle, or the new one whole: never none
        previous = now
    assert previous
    assert len(list(out.glob(".run-*"))) <= 1  # what the last kill left; the next run removes it
    assert main([*RUN, "--file", str(scenarios), "--out", str(out), "--no-report"]) == EXIT_OK
    assert not list(out.glob(".run-*"))
