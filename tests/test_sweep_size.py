"""Huge sweeps: the size and a rough time are known at once, a design past
the limit is refused before any axis is expanded, sampled or tried, and a sweep with nothing
left to do starts no cluster."""

from __future__ import annotations

from pathlib import Path

import pytest

from ddxval.compare.cli import EXIT_INPUT, EXIT_OK, main
from ddxval.compare.sweeps import run as sweep_run
from ddxval.compare.sweeps import spec as sweep_spec
from ddxval.compare.sweeps.run import run_sweep
from ddxval.compare.sweeps.spec import (
    CORE_S_BUDGET,
    CORE_S_DEFAULT,
    CORE_S_UNCERTAINTY,
    duration_text,
    load_sweep,
    read_sweep,
)
from ddxval.compare.sweeps.store import SweepStore
from ddxval.errors import ParameterError

HEAD = """
[sweep]
name = "big"
{settings}

[base]
name = "base"
duration_s = {duration}
left_voltage = {{ type = "constant", voltage_V = 10.0 }}
right_voltage = {{ type = "constant", voltage_V = 15.0 }}
"""


def _file(tmp_path: Path, body: str, duration: float = 10.0, settings: str = "") -> Path:
    path = tmp_path / "big.toml"
    path.write_text(HEAD.format(settings=settings, duration=duration) + body)
    return path


@pytest.mark.parametrize(
    ("body", "points"),
    [
        ("[grid]\nU1_V = { from = -15, to = 15, steps = 1000 }\n"
         "U2_V = { from = -15, to = 15, steps = 1000 }", 10**6),
        # 10^12 values: expanding the axis would need 8 TB, sampling 10^10 draws 80 GB
        ("[grid]\nU1_V = { from = -15, to = 15, steps = 1000000000000 }", 10**12),
        ('[grid]\nmu = { values = [0.1, 0.5] }\n[random]\ndesign = "lhs"\npoints = 5000000000\n'
         '[random.axes]\nU1_V = { distribution = "uniform", low = 0.0, high = 5.0 }', 10**10),
    ],
)
def test_a_design_past_the_limit_is_refused_at_once_with_its_size_and_time(
    tmp_path: Path, body: str, points: int
) -> None:
    path = _file(tmp_path, body)
    with pytest.raises(ParameterError) as caught:
        read_sweep(path, max_points=100_000)
    message = str(caught.value)
    assert f"points = {points}" in message
    assert "at most 100000 points" in message and f"--max-points {points}" in message
    assert "roughly" in message


def test_the_time_estimate_scales_the_measured_cost_per_point(tmp_path: Path) -> None:
    # 3 x 4 points of 10 s: each half the cost the benchmark measured for 20 s points
    body = "[grid]\nU1_V = { from = 0, to = 3, steps = 3 }\nmu = { values = [0.1, 0.2, 0.3, 0.4] }"
    spec = read_sweep(_file(tmp_path, body), max_points=12)
    assert spec.size == 12 and spec.shape == "3 x 4"
    assert spec.estimated_core_seconds() == pytest.approx(12 * CORE_S_DEFAULT / 2)
    both = read_sweep(_file(tmp_path, body, settings="uncertainty = true\nbudget = true"))
    per_point = (CORE_S_DEFAULT + CORE_S_UNCERTAINTY + CORE_S_BUDGET) / 2
    assert both.estimated_core_seconds() == pytest.approx(12 * per_point)
    assert [duration_text(s) for s in (0.2, 40, 720, 7200, 86400 * 3)] == [
        "under 1 s", "40 s", "12 min", "2.0 h", "3.0 days"]  # fmt: skip


def test_the_command_says_the_size_and_refuses_past_max_points(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    path = _file(tmp_path, "[grid]\nU1_V = { from = -15, to = 15, steps = 1000000 }")

    def no_trying(spec: object) -> None:
        raise AssertionError("tried the axis values (minutes for 10^6) before refusing")

    with monkeypatch.context() as patch:
        patch.setattr(sweep_spec, "check_axis_values", no_trying)
        code = main(["sweep", str(path), "--status", "--max-points", "1000"])
    err = capsys.readouterr().err
    assert code == EXIT_INPUT
    assert err.count("\n") == 1 and "points = 1000000" in err
    small = _file(tmp_path, "[grid]\nU1_V = { from = -15, to = 15, steps = 3 }")
    assert main(["sweep", str(small), "--status", "--out", str(tmp_path / "o")]) == EXIT_OK
    assert "sweep big: 3 points (3), roughly" in capsys.readouterr().err


def test_a_sweep_with_nothing_left_to_do_starts_no_cluster(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    spec = load_sweep(_file(tmp_path, "[grid]\nU1_V = { values = [4.0, 8.0] }", duration=0.5))
    store = SweepStore(tmp_path / "out")
    first = run_sweep(spec, store, local=True, progress=False)
    assert first.ran == 2 and first.complete

    def no_cluster(*args: object, **kwargs: object) -> None:
        raise AssertionError("a cluster was started for a sweep with nothing to do")

    monkeypatch.setattr(sweep_run, "dask_client", no_cluster)
    again = run_sweep(spec, store, workers=2, progress=False)
    assert (again.ran, again.before, again.total, again.workers) == (0, 2, 2, "nothing to run")


def test_files_that_are_not_chunks_of_the_sweep_are_named_set_aside_and_rerun(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = _file(tmp_path, "[grid]\nU1_V = { values = [4.0, 8.0] }", duration=0.5)
    out = tmp_path / "out"
    args = ["sweep", str(path), "--out", str(out), "--local", "--no-report", "--no-recording"]
    assert main(args) == EXIT_OK
    points = out / "points"
    (chunk,) = points.glob("chunk-*.parquet")
    rows = pq.read_table(chunk)
    # garbage, a foreign table, a table without our metadata, a chunk of another sweep
    (points / "junk.parquet").write_bytes(b"not parquet at all")
    pq.write_table(pa.table({"a": [1, 2]}), points / "chunk-foreign.parquet")
    pq.write_table(rows.replace_schema_metadata({}), points / "chunk-bare.parquet")
    other = rows.replace_schema_metadata({"ddxval": '{"format": "ddxval-sweep/1", "sweep": "x"}'})
    pq.write_table(other, points / "chunk-other.parquet")
    chunk.rename(points / "quarantine-me.parquet")  # this design's rows, under another name
    chunk.write_bytes(chunk.with_name("quarantine-me.parquet").read_bytes()[:100])  # truncated
    capsys.readouterr()
    assert main(["sweep", str(path), "--out", str(out), "--status"]) == EXIT_OK
    status = capsys.readouterr().out
    for name in ("junk", "chunk-foreign", "chunk-bare", "chunk-other", chunk.stem):
        assert f"{name}.parquet is not used" in status
    assert "2 of 2 points done" in status  # the renamed chunk still counts: it is whole
    (points / "quarantine-me.parquet").unlink()
    assert main(args) == EXIT_OK
    err = capsys.readouterr().err
    assert err.count("set aside") == 5 and "Traceback" not in err
    assert sorted(p.name for p in (points / "quarantine").iterdir()) == sorted(
        ["junk.parquet", "chunk-foreign.parquet", "chunk-bare.parquet", "chunk-other.parquet",
         chunk.name])  # fmt: skip
    store = SweepStore(out)
    assert sorted(store.hashes()) == sorted(rows.column("hash").to_pylist())  # run again


def test_a_second_writer_is_refused_without_emptying_the_first_ones_lock(tmp_path: Path) -> None:
    store = SweepStore(tmp_path / "out")
    with store.lock():
        held = (tmp_path / "out" / ".lock").read_text()
        with pytest.raises(BlockingIOError), SweepStore(tmp_path / "out").lock():
            pass
        assert (tmp_path / "out" / ".lock").read_text() == held != ""
