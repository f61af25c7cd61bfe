"""The result cache: hits, misses, what its key follows, eviction, damaged entries, two
processes at once, and the command line's ``--cache``, ``--no-cache`` and marks of reuse.

Every test has its own empty cache (``conftest.own_result_cache``); the scenarios are short
(1 s), and most runs compare the reference with a counting simulator, which says how often it
was asked to simulate: zero on a run the cache answers whole."""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import os
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import platformdirs
import pytest

from ddxval.compare import simulators
from ddxval.compare.cli import EXIT_OK, main
from ddxval.compare.outputs import plots
from ddxval.compare.pipeline import cache as cache_module
from ddxval.compare.pipeline import content_hash
from ddxval.compare.pipeline.bundle import read_bundle, results_document
from ddxval.compare.pipeline.cache import (
    ENTRIES,
    FIGURE,
    HEADER,
    RESULT,
    ResultCache,
    default_directory,
    parse_size,
    scenario_keys,
)
from ddxval.compare.pipeline.metrics import METRICS
from ddxval.compare.pipeline.results import SuiteResult
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.simulators import register, registered, unregister
from ddxval.errors import ParameterError, SimulationError
from ddxval.reference.options import ReferenceOptions
from ddxval.reference.simulator import SIMULATOR as REFERENCE
from ddxval.scenario import Scenario, paper_scenario
from ddxval.simulator import Convergence, Failure, Simulator
from ddxval.trajectory import Trajectory
from tests.conftest import shifted


@dataclasses.dataclass(frozen=True)
class CountingOptions:
    """How far east of the reference the counting simulator's robot drives, m; whether it
    fails instead."""

    offset_m: float = 0.01
    fail: bool = False


class Counting(Simulator):
    """The reference's trajectory moved east, counting the scenarios it is asked to simulate
    (its estimate is exact: itself)."""

    name = "counting"
    label = "counting"
    options_type = CountingOptions

    def __init__(self) -> None:
        self.simulated: list[str] = []

    def simulate(self, scenario: Scenario) -> Trajectory:
        self.simulated.append(scenario.name)
        if self.options(scenario).fail:
            raise SimulationError("asked to fail", 0.5)
        return shifted(REFERENCE.simulate(scenario), self.name, self.options(scenario).offset_m,
                       0.0)  # fmt: skip

    def convergence(self, scenarios: Sequence[Scenario],
                    trajectories: Sequence[Trajectory]) -> list[Convergence | Failure]:  # fmt: skip
        return [Convergence("exact", t, 0.0) for t in trajectories]


@pytest.fixture
def counting() -> Iterator[Counting]:
    simulator = register(Counting())
    try:
        yield simulator  # type: ignore[misc]
    finally:
        unregister(simulator.name)


def _scenarios(*names: str) -> list[Scenario]:
    """1 s scenarios; those whose names start with different letters differ in their right
    voltage (a: 12 V, b: 13 V...)."""
    return [paper_scenario(name, 10.0, 12.0 + ord(name[0]) - ord("a"), duration_s=1.0)
            for name in names]  # fmt: skip


def _run(scenarios: list[Scenario], counting: Counting, cache: ResultCache | None,
         lines: list[str] | None = None) -> SuiteResult:  # fmt: skip
    return run_suite(scenarios, simulators=[REFERENCE, counting], budgets=False,
                     cache=cache, progress=None if lines is None else lines.append)  # fmt: skip


def _numbers(result: SuiteResult) -> object:
    """Every number of a run as its results.json has them, what says where they came from
    (run info, reuse marks) left out."""
    document = results_document(result, {})
    for record in document["scenarios"]:  # type: ignore[union-attr]
        record.pop("reused_from")
    document.pop("info")  # type: ignore[union-attr]
    return json.loads(json.dumps(document, default=repr, allow_nan=True))


def test_a_second_run_reads_every_scenario_back_and_says_so(
    tmp_path: Path, counting: Counting
) -> None:
    cache = ResultCache(tmp_path / "cache", computed_by="ddxval run, bundle 0123456789abcdef")
    first = _run(_scenarios("a", "b"), counting, cache)
    assert counting.simulated == ["a", "b"] and not first.reused
    lines: list[str] = []
    second = _run(_scenarios("a", "b"), counting, cache, lines)
    assert counting.simulated == ["a", "b"]  # nothing simulated again
    assert [item.reused.computed_by for item in second.reused] == [  # type: ignore[union-attr]
        "ddxval run, bundle 0123456789abcdef"] * 2
    assert _numbers(second) == _numbers(first)
    assert second.info["result cache"] == f"2 of 2 scenarios reused from {tmp_path / 'cache'}"
    assert lines[0].startswith("[1/2] a (from the cache, computed by ddxval run, bundle 0123")
    # Another scenario joins: only it is simulated.
    third = _run(_scenarios("a", "b", "c"), counting, cache)
    assert counting.simulated == ["a", "b", "c"]
    assert [item.reused is not None for item in third.scenarios] == [True, True, False]


def test_an_entry_serves_a_scenario_of_another_name_with_the_same_physics(
    tmp_path: Path, counting: Counting
) -> None:
    cache = ResultCache(tmp_path / "cache")
    (first,) = _run(_scenarios("first"), counting, cache).scenarios
    renamed = _scenarios("first")[0].replace(name="second", description="the same, renamed")
    (item,) = _run([renamed], counting, cache).scenarios
    assert counting.simulated == ["first"] and item.reused is not None
    assert item.scenario == renamed
    assert {run.trajectory.scenario for run in item.runs.values()} == {"second"}  # type: ignore[union-attr]
    assert item.comparisons["counting"].metrics == first.comparisons["counting"].metrics


def test_a_run_that_failed_is_not_kept(tmp_path: Path, counting: Counting) -> None:
    cache = ResultCache(tmp_path / "cache")
    scenario = _scenarios("a")[0].with_options("counting", CountingOptions(fail=True))
    for _ in range(2):
        (item,) = _run([scenario], counting, cache).scenarios
        assert item.failures and item.reused is None
    assert counting.simulated == ["a", "a"] and not cache.usage()


def _key(scenario: Scenario, **options: object) -> str:
    chosen = {"metrics": list(METRICS), "uncertainty": True, "budget": False,
              "simulators": list(registered())} | options  # fmt: skip
    (key,) = scenario_keys([scenario], chosen["metrics"], chosen["uncertainty"],  # type: ignore[arg-type]
                           chosen["budget"], chosen["simulators"])  # type: ignore[arg-type]  # fmt: skip
    return key


def test_the_key_follows_everything_results_depend_on_and_nothing_else() -> None:
    base = _scenarios("a")[0]
    key = _key(base)
    assert _key(base.replace(name="b", description="words")) == key
    changed = [
        base.replace(duration_s=1.5),  # a scenario field
        base.replace(parameters=base.parameters.replace(mass_kg=5.5)),  # a robot parameter
        base.with_options("reference", ReferenceOptions(rtol=1e-9)),  # a simulator option
        base.replace(budget="report"),  # what the study does with it
    ]
    keys = [_key(scenario) for scenario in changed]
    keys += [_key(base, metrics=["position_error_final_m"]), _key(base, uncertainty=False),
             _key(base, budget=True), _key(base, simulators=["reference"])]  # fmt: skip
    assert len({key, *keys}) == len(keys) + 1


def test_the_key_follows_the_package_versions_and_ddxval_s_own_source(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    base = _scenarios("a")[0]
    key = _key(base)
    real = content_hash.metadata.version
    content_hash._versions.cache_clear()
    with monkeypatch.context() as patch:
        patch.setattr(content_hash.metadata, "version",
                      lambda name: "99.0" if name == "scipy" else real(name))  # fmt: skip
        assert _key(base) != key
        content_hash._versions.cache_clear()
    # ddxval's source: a package of one module, edited by a comment.
    package = tmp_path / "edited_source"
    package.mkdir()
    (package / "__init__.py").write_text("VALUE = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(content_hash, "SOURCE_PACKAGES", ("edited_source",))
    digests = []
    for text in ("VALUE = 1\n", "VALUE = 1  # the same value\n"):
        (package / "__init__.py").write_text(text)
        content_hash.source_digest.cache_clear()
        digests.append(content_hash.source_digest())
    content_hash.source_digest.cache_clear()
    content_hash._versions.cache_clear()
    assert digests[0] != digests[1]
    assert list(content_hash.source_files().values()) == ["edited_source/__init__.py"]


PLUGIN = '''
import dataclasses
from ddxval.simulator import Convergence, Simulator


@dataclasses.dataclass(frozen=True)
class Options:
    gain: float = 1.0


class Plugin(Simulator):
    name = "plugin"
    label = "plugin"
    options_type = Options

    def simulate(self, scenario):
        raise NotImplementedError

    def convergence(self, scenarios, trajectories):
        return [Convergence("none", t, 0.0) for t in trajectories]


SIMULATOR = Plugin()
'''


def test_the_key_follows_a_plugins_source(tmp_path: Path,
                                          monkeypatch: pytest.MonkeyPatch) -> None:  # fmt: skip
    # The same plugin name and defaults from two modules whose source differs by a comment.
    monkeypatch.syspath_prepend(str(tmp_path))
    base = _scenarios("a")[0]
    keys = []
    for module, comment in (("plugin_a", ""), ("plugin_b", "# edited\n")):
        (tmp_path / f"{module}.py").write_text(comment + PLUGIN)
        simulators.load(f"{module}:SIMULATOR")
        try:
            keys.append(_key(base))
        finally:
            unregister("plugin")
    assert keys[0] != keys[1] and _key(base) not in keys


def test_a_changed_scenario_misses_and_the_others_hit(tmp_path: Path, counting: Counting) -> None:
    cache = ResultCache(tmp_path / "cache")
    _run(_scenarios("a", "b"), counting, cache)
    a, b = _scenarios("a", "b")
    _run([a, b.replace(duration_s=1.5)], counting, cache)
    assert counting.simulated == ["a", "b", "b"]


def _entry(cache: ResultCache, kind: str, key: str, payload: bytes, used_s: float) -> Path:
    cache.write(kind, key, payload)
    path = cache.path(kind, key)
    os.utime(path, (used_s, used_s))
    return path


def test_eviction_deletes_the_least_recently_used_until_the_rest_fit(tmp_path: Path) -> None:
    cache = ResultCache(tmp_path / "cache")
    now = time.time()
    paths = [_entry(cache, FIGURE, f"{i:032x}", bytes(1000), now - 100 + i) for i in range(5)]
    (size,) = {p.stat().st_size for p in paths}
    assert paths[0].read_bytes().startswith(HEADER) and size > 1000
    cache.max_bytes = 3 * size + size // 2  # room for three
    assert cache.read(FIGURE, f"{1:032x}") == bytes(1000)  # a hit: entry 1 just used
    stale = cache.entries / f".{paths[0].name}.abc.tmp"  # a killed writer's temporary file
    stale.write_bytes(b"x")
    os.utime(stale, (now - 7200, now - 7200))
    assert cache.evict() == [paths[0], paths[2]]
    assert sorted(p.name for p in cache.entries.iterdir()) == sorted(
        p.name for p in (paths[1], paths[3], paths[4]))  # fmt: skip
    assert sum(size for _, size, _ in cache.usage()) <= cache.max_bytes
    assert [p for p, _, _ in cache.usage()] == [paths[3], paths[4], paths[1]]  # by last use


def test_a_run_keeps_the_cache_within_its_bound(tmp_path: Path, counting: Counting) -> None:
    cache = ResultCache(tmp_path / "cache")
    _run(_scenarios("a"), counting, cache)
    size = cache.usage()[0][1]
    small = ResultCache(tmp_path / "cache", max_bytes=int(2.5 * size))
    _run(_scenarios("b", "c", "d"), counting, small)
    kept = [path for path, _, _ in small.usage()]
    assert len(kept) == 2 and sum(s for _, s, _ in small.usage()) <= small.max_bytes
    _run(_scenarios("c", "d"), counting, small)  # the two most recent survived
    assert counting.simulated == ["a", "b", "c", "d"]


def _damage(path: Path, how: str) -> None:
    data = path.read_bytes()
    if how == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif how == "a flipped bit":
        middle = len(data) // 2
        path.write_bytes(data[:middle] + bytes([data[middle] ^ 1]) + data[middle + 1:])
    elif how == "empty":
        path.write_bytes(b"")
    elif how == "garbage":
        path.write_bytes(b"\x00garbage" * 100)


@pytest.mark.parametrize("how", ["truncated", "a flipped bit", "empty", "garbage"])
def test_a_damaged_entry_is_computed_again_never_read(
    tmp_path: Path, counting: Counting, how: str
) -> None:
    cache = ResultCache(tmp_path / "cache")
    first = _run(_scenarios("a"), counting, cache)
    (path, _, _), = cache.usage()
    _damage(path, how)
    lines: list[str] = []
    again = _run(_scenarios("a"), counting, cache, lines)
    assert counting.simulated == ["a", "a"] and not again.reused
    assert _numbers(again) == _numbers(first)
    assert any(line.startswith(f"note: cache entry {path} is damaged") for line in lines)
    assert _run(_scenarios("a"), counting, cache).reused  # written whole again


def test_an_entry_whose_checksum_holds_but_whose_content_is_wrong_is_computed_again(
    tmp_path: Path, counting: Counting
) -> None:
    # Entries that pass the checksum but not their reader: not an archive, and one whose
    # record lost a field; and one filed under another scenario's key.
    cache = ResultCache(tmp_path / "cache")
    _run(_scenarios("a", "b"), counting, cache)
    key_a, key_b = scenario_keys(_scenarios("a", "b"), list(METRICS), True, False,
                                 ["reference", "counting"])  # fmt: skip
    for payload in (b"not a zip archive", _without_a_field(cache.read(RESULT, key_a)),  # type: ignore[arg-type]
                    cache.read(RESULT, key_b)):  # fmt: skip
        cache.write(RESULT, key_a, payload)  # type: ignore[arg-type]
        lines: list[str] = []
        (item, _) = _run(_scenarios("a", "b"), counting, cache, lines).scenarios
        assert item.reused is None and "damaged" in lines[0]
    assert counting.simulated == ["a", "b", "a", "a", "a"]


def _without_a_field(payload: bytes) -> bytes:
    import io
    import zipfile

    source = zipfile.ZipFile(io.BytesIO(payload))
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as target:
        for name in source.namelist():
            data = source.read(name)
            if name == "entry.json":
                document = json.loads(data)
                del document["scenario"]["runs"]["reference"]["convergence"]["method"]
                data = json.dumps(document).encode()
            target.writestr(name, data)
    return buffer.getvalue()


def _write_many(directory: str, key: str, fill: int, times: int) -> None:
    cache = ResultCache(directory, max_bytes=10**9)
    for _ in range(times):
        cache.write(RESULT, key, bytes([fill]) * 2_000_000)
    assert not cache.problems


def test_two_processes_writing_one_entry_never_show_a_reader_half_of_it(tmp_path: Path) -> None:
    context = multiprocessing.get_context("fork")
    key = "ab" * 16
    writers = [context.Process(target=_write_many, args=(str(tmp_path), key, fill, 40))
               for fill in (1, 2)]  # fmt: skip
    for writer in writers:
        writer.start()
    reader = ResultCache(tmp_path)
    seen = set()
    while any(writer.is_alive() for writer in writers):
        payload = reader.read(RESULT, key)
        if payload is not None:
            seen.add(payload[:1] * len(payload) == payload and len(payload) == 2_000_000)
    for writer in writers:
        writer.join()
        assert writer.exitcode == 0
    assert seen <= {True} and not reader.problems
    assert not list(reader.entries.glob(".*.tmp"))  # no temporary file left behind


def _run_suite_in_child(directory: str) -> None:
    cache = ResultCache(directory)
    run_suite(_scenarios("a", "b", "c"), simulators=[REFERENCE], uncertainty=False,
              budgets=False, cache=cache)  # fmt: skip
    assert not cache.problems


def test_two_runs_at_once_share_one_cache(tmp_path: Path) -> None:
    context = multiprocessing.get_context("fork")
    runs = [context.Process(target=_run_suite_in_child, args=(str(tmp_path),)) for _ in range(2)]
    for run in runs:
        run.start()
    for run in runs:
        run.join()
        assert run.exitcode == 0
    cache = ResultCache(tmp_path)
    result = run_suite(_scenarios("a", "b", "c"), simulators=[REFERENCE], uncertainty=False,
                       budgets=False, cache=cache)  # fmt: skip
    assert len(result.reused) == 3 and not cache.problems


def test_sizes_and_the_default_place(monkeypatch: pytest.MonkeyPatch) -> None:
    assert parse_size("500MB") == 500 * 10**6 and parse_size("2 GiB") == 2 * 2**30
    assert parse_size("1e9") == 10**9 and parse_size("1500000") == 1_500_000
    for bad in ("lots", "-5MB", "10 parsecs", "1kB"):
        with pytest.raises(ParameterError):
            parse_size(bad)
    monkeypatch.delenv(cache_module.DIRECTORY_VARIABLE)
    assert default_directory() == platformdirs.user_cache_path("ddxval", appauthor=False)


TINY = """
[[scenario]]
name = "tiny"
duration_s = 1.0
left_voltage = { type = "constant", voltage_V = 10.0 }
right_voltage = { type = "constant", voltage_V = 12.0 }
"""
RUN = ["run", "--tolerances", "none", "--no-uncertainty"]


def test_the_command_line_reuses_marks_and_bypasses_the_cache(
    tmp_path: Path, own_result_cache: Path, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    scenarios = tmp_path / "tiny.toml"
    scenarios.write_text(TINY)
    out = tmp_path / "out"
    run = [*RUN, "--file", str(scenarios), "--out", str(out)]
    assert main([*run, "--no-cache"]) == EXIT_OK
    assert not own_result_cache.exists()  # --no-cache: nothing kept
    assert main(run) == EXIT_OK
    first = read_bundle(out / "bundle")
    kept = sorted(path.suffix for path in (own_result_cache / ENTRIES).iterdir())
    assert not first.reused and kept == [".png", ".result", ".rrd"]  # + figure, recording

    def no_drawing(*args: object) -> None:
        raise AssertionError("a figure the cache holds was drawn again")

    capsys.readouterr()
    with monkeypatch.context() as patch:
        patch.setattr(plots, "plot_scenario", no_drawing)
        assert main(run) == EXIT_OK
    assert "result cache: 1 of 1 scenarios reused" in capsys.readouterr().err
    second = read_bundle(out / "bundle")
    (item,) = second.reused
    assert item.reused.computed_by == f"ddxval run, bundle {first.info['bundle id']}"  # type: ignore[union-attr]
    document = json.loads((out / "bundle" / "results.json").read_text())
    assert document["scenarios"][0]["reused_from"]["computed_by"] == item.reused.computed_by  # type: ignore[union-attr]
    report = (out / "report" / "report.md").read_text()
    assert "Computed by this run: 0 of 1 scenarios." in report
    assert f"Results from the result cache, computed by {item.reused.computed_by}" in report  # type: ignore[union-attr]
    # --cache DIR: another cache, which starts empty.
    other = tmp_path / "other-cache"
    assert main([*run, "--cache", str(other)]) == EXIT_OK
    assert not read_bundle(out / "bundle").reused and (other / ENTRIES).is_dir()


def test_check_report_and_record_take_the_run_s_output_directory(tmp_path: Path) -> None:
    scenarios = tmp_path / "tiny.toml"
    scenarios.write_text(TINY)
    out = tmp_path / "out"
    assert main([*RUN, "--file", str(scenarios), "--out", str(out), "--no-report",
                 "--no-recording"]) == EXIT_OK  # fmt: skip
    assert main(["check", str(out), "--tolerances", "none"]) == EXIT_OK
    assert main(["report", str(out)]) == EXIT_OK
    assert (out / "report" / "report.md").is_file()
    assert main(["record", str(out)]) == EXIT_OK
    assert (out / "ddxval.rrd").is_file()


def test_a_sweep_reads_points_it_ran_before_into_another_store(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('[sweep]\nname = "s"\n[base]\nname = "b"\nduration_s = 1.0\n'
                     'left_voltage = { type = "constant", voltage_V = 10.0 }\n'
                     'right_voltage = { type = "constant", voltage_V = 12.0 }\n'
                     '[grid]\nU1_V = { values = [8.0, 10.0] }\n')  # fmt: skip
    command = ["sweep", str(sweep), "--local", "--no-report", "--no-recording"]
    assert main([*command, "--out", str(tmp_path / "first")]) == EXIT_OK

    def refuse(scenarios: object) -> list[object]:
        raise AssertionError("a point the cache holds was simulated again")

    for name in ("reference", "mujoco"):
        monkeypatch.setattr(registered()[name], "simulate_batch", refuse)
    assert main([*command, "--out", str(tmp_path / "second")]) == EXIT_OK


def test_a_cache_that_cannot_be_written_costs_the_run_nothing_but_a_note(
    tmp_path: Path, counting: Counting
) -> None:
    directory = tmp_path / "cache"
    directory.mkdir()
    (directory / ENTRIES).write_text("a file where the entries' folder belongs")
    lines: list[str] = []
    for _ in range(2):
        result = _run(_scenarios("a"), counting, ResultCache(directory), lines)
        assert not result.reused and result.scenarios[0].comparisons
    assert counting.simulated == ["a", "a"]
    assert sum("cannot be written" in line for line in lines) == 2  # once per run
