"""Running sweeps: the same numbers as `ddxval run`, resuming after kill -9, Dask = local,
failed points recorded, the store, the report and the recording."""

from __future__ import annotations

import gc
import json
import logging
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
import pyarrow.parquet as pq
import pytest
from rerun.chunk import RrdReader
from threadpoolctl import threadpool_info

from ddxval.compare.cli import (
    EXIT_OK,
    EXIT_SIMULATION_FAILED,
    GC_THRESHOLDS,
    main,
    process_settings,
)
from ddxval.compare.pipeline.bundle import read_bundle
from ddxval.compare.sweeps.cluster import HEARTBEAT_LOST, QuietShutdown, dask_client
from ddxval.compare.sweeps.report import write_sweep_report
from ddxval.compare.sweeps.run import run_sweep
from ddxval.compare.sweeps.spec import load_sweep
from ddxval.compare.sweeps.store import SweepStore
from ddxval.mjcf import build as mjcf_build
from ddxval.mjcf.simulate import prepare
from ddxval.simulator import THREADS_VARIABLE

ROOT = Path(__file__).resolve().parent.parent
GRID = """
[sweep]
name = "grid"
chunk_size = 4

[base]
name = "base"
duration_s = 2.0
left_voltage = { type = "constant", voltage_V = 10.0 }
right_voltage = { type = "constant", voltage_V = 15.0 }
reference = { contact_law = "coulomb", method = "BDF" }

[grid]
U1_V = { values = [4.0, 12.0] }
mu = { values = [0.1, 0.6] }
"""
SAME_SCENARIOS = "".join(
    f"""
[[scenario]]
name = "s{i}"
duration_s = 2.0
mu = {mu}
left_voltage = {{ type = "constant", voltage_V = {u1} }}
right_voltage = {{ type = "constant", voltage_V = 15.0 }}
reference = {{ contact_law = "coulomb", method = "BDF" }}
"""
    for i, (u1, mu) in enumerate([(4.0, 0.1), (4.0, 0.6), (12.0, 0.1), (12.0, 0.6)])
)
"""The grid's four points as a scenario file, in the grid's order (U1 slowest)."""


def _spec(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _rows(directory: Path) -> list[dict]:
    files = sorted((directory / "points").glob("chunk-*.parquet"))
    return [row for f in files for row in pq.read_table(f).to_pylist()]


@pytest.fixture(scope="module")
def grid_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`ddxval sweep --local` on the 2 x 2 grid, report and recording included."""
    directory = tmp_path_factory.mktemp("grid")
    spec = _spec(directory, GRID)
    assert main(["sweep", str(spec), "--local", "--out", str(directory / "out")]) == EXIT_OK
    return directory


def test_a_grid_gives_the_same_metrics_as_ddxval_run_point_by_point(
    grid_run: Path, tmp_path: Path
) -> None:
    scenarios = _spec(tmp_path, SAME_SCENARIOS, "same.toml")
    code = main(
        [
            "run",
            "--file",
            str(scenarios),
            "--out",
            str(tmp_path / "run"),
            "--tolerances",
            "none",
            "--no-uncertainty",
            "--no-recording",
            "--no-report",
        ]
    )
    assert code == EXIT_OK
    suite = read_bundle(tmp_path / "run" / "bundle")
    rows = sorted(_rows(grid_run / "out"), key=lambda row: row["point"])
    assert [row["point"] for row in rows] == [0, 1, 2, 3]
    spec = load_sweep(grid_run / "sweep.toml")
    for row, item in zip(rows, suite.scenarios, strict=True):
        assert (row["U1_V"], row["mu"]) == (
            item.scenario.left_voltage(0.0),
            item.scenario.friction_coefficient,
        )
        assert not row["failed"] and row["failure"] == ""
        metrics = item.comparisons["mujoco"].metrics
        for key in spec.metrics:
            expected, got = metrics[key], row[f"mujoco.{key}"]
            assert (math.isnan(expected) and math.isnan(got)) or got == pytest.approx(
                expected, rel=1e-12, abs=1e-15
            ), key
        # the Frechet distances were not asked for: no column claims them
        assert "mujoco.frechet_m" not in row and "frechet_m" in metrics
        assert row["wall_s"] > 0 and row["mujoco.wall_s"] > 0 and row["reference.wall_s"] > 0


def test_a_sweep_writes_its_report_and_recording(grid_run: Path) -> None:
    out = grid_run / "out"
    text = (out / "report" / "report.md").read_text()
    assert "# Sweep `grid`" in text and "4 of 4 points done, 0 failed." in text
    assert "drift_per_path_length <= 0.01 at" in text
    assert "(not computed: frechet_m, frechet_partial_m)" in text
    figures = sorted(p.name for p in (out / "report" / "figures").iterdir())
    assert figures == ["distribution__mujoco.png", "map_U1_V__mu__mujoco.png"]
    header = (out / "report" / "summary.csv").read_text().splitlines()[0]
    assert header.startswith("simulator,metric,unit,points,min,median")
    assert (out / "sweep.rrd").stat().st_size > 2_000


def test_status_says_how_far_a_sweep_is(grid_run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = grid_run / "sweep.toml"
    assert main(["sweep", str(spec), "--status", "--out", str(grid_run / "out")]) == EXIT_OK
    assert "4 of 4 points done (0 failed), 0 to run; 1 chunk files" in capsys.readouterr().out
    empty = grid_run / "empty"
    assert main(["sweep", str(spec), "--status", "--out", str(empty)]) == EXIT_OK
    assert "0 of 4 points done (0 failed), 4 to run" in capsys.readouterr().out


def test_a_sweep_killed_mid_way_resumes_to_exactly_every_row_once(tmp_path: Path) -> None:
    # 12 one-point chunks of 3 s each; the run is killed (SIGKILL, no cleanup) once two chunk
    # files exist; the second run must add exactly the missing rows.
    spec = _spec(
        tmp_path,
        GRID.replace("chunk_size = 4", "chunk_size = 1")
        .replace("duration_s = 2.0", "duration_s = 3.0")
        .replace(
            "mu = { values = [0.1, 0.6] }", "mu = { values = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6] }"
        ),
    )
    out = tmp_path / "out"
    points = out / "points"
    child = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ddxval.compare",
            "sweep",
            str(spec),
            "--local",
            "--out",
            str(out),
            "--no-report",
            "--no-recording",
        ],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(points.glob("chunk-*.parquet"))) < 2:
        assert child.poll() is None, "the sweep ended before it could be killed"
        time.sleep(0.01)
    os.kill(child.pid, signal.SIGKILL)
    child.wait()
    written = len(_rows(out))
    assert 2 <= written < 12
    assert (
        main(["sweep", str(spec), "--local", "--out", str(out), "--no-report", "--no-recording"])
        == EXIT_OK
    )
    rows = _rows(out)
    assert len(rows) == 12
    assert len({row["hash"] for row in rows}) == 12
    assert sorted(row["point"] for row in rows) == list(range(12))
    assert not list(points.glob(".*"))  # no temporary file left behind


def _worker_keeps_log(message: str) -> bool:
    """Whether a worker's ``distributed.worker`` logger lets an ERROR record of MESSAGE out."""
    record = logging.LogRecord("distributed.worker", logging.ERROR, "", 0, message, None, None)
    return bool(logging.getLogger("distributed.worker").filter(record))


def test_a_closing_worker_still_drops_the_lost_heartbeat() -> None:
    # A closing worker tears its plugins down before it stops its heartbeat: the filter must
    # outlive the teardown (one heartbeat in flight as the scheduler closed printed its
    # traceback after Ctrl-C on a loaded machine).
    logger = logging.getLogger("distributed.worker")
    filters = logger.filters[:]
    try:
        plugin = QuietShutdown()
        plugin.setup(worker=None)
        plugin.teardown(worker=None)
        assert not _worker_keeps_log(HEARTBEAT_LOST + ".")
        assert _worker_keeps_log("Failed to send to scheduler")
    finally:
        logger.filters[:] = filters


def _sigint_blocked() -> bool:
    """Whether SIGINT is blocked in the calling thread (a worker that never sees Ctrl-C)."""
    return signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, set())


def _blas_threads() -> set[int]:
    """The thread counts of the BLAS libraries loaded in this process."""
    return {info["num_threads"] for info in threadpool_info() if info["user_api"] == "blas"}


def test_a_local_cluster_of_two_workers_writes_what_the_local_path_writes(tmp_path: Path) -> None:
    path = _spec(tmp_path, GRID.replace("chunk_size = 4", "chunk_size = 2"))
    spec = load_sweep(path)
    local, dask = SweepStore(tmp_path / "local"), SweepStore(tmp_path / "dask")
    assert run_sweep(spec, local, local=True, progress=False).complete
    outcome = run_sweep(spec, dask, workers=2, progress=False)
    assert outcome.complete and "LocalCluster, 2 workers" in outcome.workers
    # and a cluster that runs already, reached by its scheduler's address (`--scheduler`);
    # each worker's MuJoCo rollouts run on its own single thread
    with dask_client(2, None, setup=process_settings) as client:
        address = client.scheduler.address  # type: ignore[attr-defined]
        code = main(
            [
                "sweep",
                str(path),
                "--scheduler",
                address,
                "--out",
                str(tmp_path / "remote"),
                "--no-report",
                "--no-recording",
            ]
        )
        assert code == EXIT_OK
        threads = client.run(os.getenv, THREADS_VARIABLE)  # type: ignore[attr-defined]
        kept = client.run(_worker_keeps_log, "Failed to send to scheduler")  # type: ignore[attr-defined]
        dropped = client.run(_worker_keeps_log, HEARTBEAT_LOST + ".")  # type: ignore[attr-defined]
        handlers = client.run(mujoco.get_mju_user_warning)  # type: ignore[attr-defined]
        blas = client.run(_blas_threads)  # type: ignore[attr-defined]
        deaf = client.run(_sigint_blocked)  # type: ignore[attr-defined]
        collector = client.run(gc.get_threshold)  # type: ignore[attr-defined]
    assert list(threads.values()) == ["1", "1"]
    # the workers of a cluster we own drop only the shutdown race's lost heartbeat
    assert list(kept.values()) == [True, True] and list(dropped.values()) == [False, False]
    # the setup ran in each worker: MuJoCo's warnings there are not printed
    assert [handler.__name__ for handler in handlers.values()] == ["_ignore_warning"] * 2
    assert list(blas.values()) == [{1}, {1}]  # and numpy's and scipy's BLAS run on one thread
    assert list(deaf.values()) == [True, True]  # a Ctrl-C to the group is this process's alone
    assert list(collector.values()) == [GC_THRESHOLDS] * 2  # and Python's collector less often
    assert not _sigint_blocked()
    remote = SweepStore(tmp_path / "remote")
    assert [p.name for p in local.files()] == [p.name for p in dask.files()]
    assert [p.name for p in local.files()] == [p.name for p in remote.files()]

    def content(store: SweepStore) -> list[dict]:
        table = store.read()
        keep = [name for name in table.column_names if not name.endswith("wall_s")]
        return sorted(table.select(keep).to_pylist(), key=lambda row: row["point"])

    assert content(local) == content(dask) == content(remote)
    assert pq.read_schema(local.files()[0]) == pq.read_schema(dask.files()[0])


def test_points_that_fail_are_recorded_with_their_message_and_the_sweep_goes_on(
    tmp_path: Path,
) -> None:
    # 9e9 V on both motors sends MuJoCo's wheels beyond mjMAXVAL at t = 1.84 s (as in the
    # suite's own failure test): the 1 s points are calm, the 3 s points fail. And
    # mujoco.timestep_s = 0.003 with sample_period_s = 0.01 is a point that cannot be built
    # (each value alone is valid on the base, which samples every 0.012 s).
    spec = _spec(
        tmp_path,
        """
[sweep]
name = "failing"
chunk_size = 8

[base]
name = "base"
duration_s = 3.0
sample_period_s = 0.012
left_voltage = { type = "constant", voltage_V = 9e9 }
right_voltage = { type = "constant", voltage_V = 9e9 }

[grid]
duration_s = { values = [1.2, 3.0] }
"mujoco.timestep_s" = { values = [0.001, 0.003] }
sample_period_s = { values = [0.012, 0.01] }
""",
    )
    out = tmp_path / "out"
    code = main(["sweep", str(spec), "--local", "--out", str(out), "--no-recording"])
    assert code == EXIT_SIMULATION_FAILED
    rows = {(r["duration_s"], r["mujoco.timestep_s"], r["sample_period_s"]): r for r in _rows(out)}
    assert len(rows) == 8
    calm = rows[(1.2, 0.001, 0.012)]
    assert not calm["failed"] and calm["failure"] == ""
    assert calm["mujoco.position_error_final_m"] >= 0
    runaway = rows[(3.0, 0.001, 0.012)]
    assert runaway["failed"] and "mujoco failed on failing-" in runaway["failure"]
    assert "mjWARN" in runaway["failure"] and math.isnan(runaway["mujoco.position_error_final_m"])
    clash = rows[(1.2, 0.003, 0.01)]
    assert clash["failed"] and "sample_period_s = 0.01" in clash["failure"]
    assert "a whole multiple of mujoco.timestep_s = 0.003" in clash["failure"]
    failed = sorted(key for key, row in rows.items() if row["failed"])
    assert failed == [
        (1.2, 0.003, 0.01),
        (3.0, 0.001, 0.01),
        (3.0, 0.001, 0.012),
        (3.0, 0.003, 0.01),
        (3.0, 0.003, 0.012),
    ]
    report = (out / "report" / "report.md").read_text()
    assert "5 points failed" in report


def test_the_sweep_command_refuses_bad_files_and_arguments_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = _spec(tmp_path, GRID.replace("mu = { values", "mu = { valuez"))
    assert main(["sweep", str(bad)]) == 3
    error = capsys.readouterr().err.strip()
    assert error.count("\n") == 0 and str(bad) in error and "valuez" in error
    good = _spec(tmp_path, GRID, "good.toml")
    assert main(["sweep", str(good), "--workers", "0"]) == 3
    assert "--workers = 0" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["sweep", str(good), "--local", "--workers", "2"])


def test_uncertainty_and_budget_columns_when_asked(tmp_path: Path) -> None:
    spec = load_sweep(
        _spec(
            tmp_path,
            GRID.replace(
                "chunk_size = 4",
                "chunk_size = 2\nuncertainty = true\nbudget = true\n"
                'metrics = ["position_error_final_m", "frechet_m"]',
            ).replace("U1_V = { values = [4.0, 12.0] }", "U1_V = { values = [12.0] }"),
        )
    )
    store = SweepStore(tmp_path / "out")
    assert run_sweep(spec, store, local=True, progress=False).complete
    rows = store.read().to_pylist()
    assert len(rows) == 2
    for row in rows:
        assert set(row) >= {
            "mujoco.frechet_m",
            "mujoco.uncertainty.frechet_m",
            "reference.uncertainty.position_error_final_m",
            "budget.residual_m",
        }
        assert "mujoco.drift_per_path_length" not in row
        # the budget closes on the coulomb law where the wheels grip (README: < 0.03 um)
        closed = row["budget.residual_m"] <= row["budget.tolerance_m"]
        assert row["budget.closed"] == closed
        assert row["budget.open"] == (0.0 if closed else 1.0)  # the map metric budget_open
        # the share of MuJoCo's steps with a wheel off the floor: a fraction, 0 where it grips
        assert 0.0 <= row["mujoco.off_contact_share"] <= 1.0
        assert row["budget.divergence_m"] == pytest.approx(
            row["mujoco.position_error_final_m"], rel=1e-9
        )
        assert 0 <= row["mujoco.uncertainty.position_error_final_m"] < 1e-3
        assert row["budget.tolerance_m"] == max(1e-6, 10 * row["budget.uncertainty_m"])
        assert (row["budget.open_cause"] == "") == closed
    grip = next(row for row in rows if row["mu"] == 0.6)
    assert grip["budget.closed"] and grip["budget.residual_m"] < 1e-6
    assert grip["mujoco.off_contact_share"] == 0.0
    assert json.loads(rows[0]["mujoco.not_applicable"] or "{}") == {}
    assert np.isfinite([r["mujoco.frechet_m"] for r in rows]).all()


def test_the_recording_holds_one_entity_per_map_oriented_like_the_axes(grid_run: Path) -> None:
    reader = RrdReader(grid_run / "out" / "sweep.rrd")
    assert [store.application_id for store in reader.recordings()] == ["ddxval"]
    assert len(reader.blueprints()) == 1
    entities: dict[str, dict[str, list]] = {}
    for chunk in reader.stream(store=reader.recordings()[0]).to_chunks():
        batch = chunk.to_record_batch()
        columns = entities.setdefault(chunk.entity_path, {})
        for name, column in zip(batch.schema.names, batch.columns, strict=True):
            columns.setdefault(name, []).extend(column.to_pylist())
    base = "/sweep/maps/U1_V__mu/mujoco"
    maps = sorted(p for p in entities if p.startswith(base) and p.endswith("/cells"))
    assert maps == [f"{base}/{m}/cells" for m in ("drift_per_path_length",
                    "final_heading_error_rad", "off_contact_share",
                    "position_error_final_m")]  # fmt: skip
    assert "/sweep/summary" in entities and "/sweep/distributions/mujoco/current_rms_A" in entities
    # the image: x (U1 = 4, 12) to the right, y (mu = 0.1, 0.6) up, so row 0 is mu = 0.6; the
    # cell of the largest divergence has the top colour of viridis, (253, 231, 37)
    cells = entities[f"{base}/position_error_final_m/cells"]
    (image_format,) = cells["Image:format"][0]
    assert (image_format["width"], image_format["height"]) == (2, 2)
    pixels = np.array(cells["Image:buffer"][0][0], dtype=np.uint8).reshape(2, 2, 3)
    rows = _rows(grid_run / "out")
    worst = max(rows, key=lambda row: row["mujoco.position_error_final_m"])
    column, row = [4.0, 12.0].index(worst["U1_V"]), [0.6, 0.1].index(worst["mu"])
    assert tuple(pixels[row, column]) == (253, 231, 37)


def test_the_sweep_report_lists_every_open_budget_with_its_cause(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The twin's wheels made stiffer behind the budget's back (solref 0.01 in the MJCF only,
    # as in test_a_twin_changed_behind_the_budgets_back_leaves_it_open): at mu = 0.6 every
    # step's prediction holds on the options it is told, so the gap left is a cause no step
    # models; the point is open and listed.
    original = mjcf_build._set_wheel_geom

    def stiffer(geom, parameters, options):  # type: ignore[no-untyped-def]
        original(geom, parameters, options)
        geom.solref = [0.01, 1.0]

    monkeypatch.setattr(mjcf_build, "_set_wheel_geom", stiffer)
    prepare.cache_clear()
    text = GRID.replace("chunk_size = 4", "chunk_size = 1\nuncertainty = true\nbudget = true")
    text = text.replace("U1_V = { values = [4.0, 12.0] }", "U1_V = { values = [12.0] }")
    text = text.replace("mu = { values = [0.1, 0.6] }", "mu = { values = [0.6] }")
    spec = load_sweep(_spec(tmp_path, text.replace("duration_s = 2.0", "duration_s = 1.0")))
    store = SweepStore(tmp_path / "out")
    try:
        assert run_sweep(spec, store, local=True, progress=False).complete
    finally:
        prepare.cache_clear()
    (row,) = store.read().to_pylist()
    assert row["budget.closed"] is False
    assert row["budget.open_cause"].startswith("a cause no step models")
    report = write_sweep_report(spec, store, tmp_path / "report").read_text()
    assert "closes at 0 of 1 points with a budget (0.0%)" in report
    (line,) = [x for x in report.splitlines() if x.startswith("| U1_V = 12, mu = 0.6 |")]
    assert "a cause no step models" in line
    listed = (tmp_path / "report" / "open_budgets.csv").read_text().splitlines()
    assert len(listed) == 2 and "a cause no step models" in listed[1]


class _InterruptsInItsFinaliser:
    """Ctrl-C arriving while Python runs this object's ``__del__``: the handler's
    KeyboardInterrupt is raised there, where Python can only print it ("Exception ignored in"),
    as it can be in a Dask future's finaliser."""

    def __del__(self) -> None:
        signal.raise_signal(signal.SIGINT)


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")  # the swallowed one
def test_a_ctrl_c_swallowed_in_a_finaliser_still_stops_the_sweep_after_its_chunk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # chunks of one point: the first chunk's task is interrupted in a finaliser and returns its
    # rows; the sweep writes them and stops there (exit 130 from the CLI), the other three
    # points left for the next run
    from ddxval.compare.sweeps import run as sweep_run

    real = sweep_run.run_chunk

    def interrupted_once(job: object) -> object:
        rows = real(job)  # type: ignore[arg-type]
        if not getattr(interrupted_once, "done", False):
            interrupted_once.done = True  # type: ignore[attr-defined]
            _InterruptsInItsFinaliser()  # dropped at once: its __del__ runs here
        return rows

    monkeypatch.setattr(sweep_run, "run_chunk", interrupted_once)
    spec = load_sweep(_spec(tmp_path, GRID.replace("chunk_size = 4", "chunk_size = 1")))
    store = SweepStore(tmp_path / "out")
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, store, local=True, progress=False)
    assert len(store.files()) == 1
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # put back
