"""The content hash of a scenario's results: everything they depend on, in 32 hex digits.

One hash, two users: a sweep keys each point's row by it (``ddxval.compare.sweeps``), and the
result cache keys each scenario's results by it (``ddxval.compare.pipeline.cache``), so a point
a sweep computed and the same scenario run by ``ddxval run`` share one entry.

What enters it (``point_hash``):

- the scenario's table (``scenario_file.scenario_table``) without its name and description;
- the options that change results (``result_options``): which metrics, whether uncertainties
  and budgets are computed, the simulators in their order and, for each from outside ddxval,
  its distribution, version, source digest and default options
  (``ddxval.compare.simulators.provenance``);
- the versions of the packages results depend on (``HASHED_VERSIONS``) and a digest of
  ddxval's own source that computes them (``source_digest``): an edited checkout, whose version
  number stays the same, computes afresh.
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Iterable, Mapping
from importlib import metadata, util
from pathlib import Path

from ddxval.compare.simulators import OWN_DISTRIBUTION, provenance, registered

HASHED_VERSIONS = ("ddxval", "mujoco", "numpy", "scipy")
"""Packages whose versions enter every hash (a new version computes afresh)."""
SOURCE_PACKAGES = ("bgmodel", "ddxval", "ddxval.reference", "ddxval.mjcf", "ddxval.compare",
                   "ddxval_drake")  # fmt: skip
"""The packages of the ddxval distribution whose source ``source_digest`` reads."""
PRESENTATION = ("outputs",)
"""Folders of ``ddxval.compare`` that only present results (report, figures, recording): no
result depends on them, so they stay out of ``source_digest``."""
SOURCE_SUFFIXES = (".py", ".xml", ".toml")
"""The files of a package that can change a result: code, the MJCF model, the built-in
scenarios and sweeps."""


def result_options(
    metrics: Iterable[str], uncertainty: bool, budget: bool, simulators: Iterable[str]
) -> dict[str, object]:
    """What, besides its scenario, a scenario's results depend on: the metrics computed,
    whether uncertainties and budgets are, the simulators (in their order) and, for each from
    outside ddxval (whose version is hashed anyway), its distribution, version, source digest
    and default options."""
    names = list(simulators)
    options: dict[str, object] = {"metrics": list(metrics), "uncertainty": uncertainty,
                                  "budget": budget, "simulators": names}  # fmt: skip
    loaded = registered()
    plugins = {name: {k: v for k, v in provenance(name).items() if k != "origin"}
               for name in names if name in loaded
               and provenance(name)["distribution"] != OWN_DISTRIBUTION}  # fmt: skip
    if plugins:
        options["plugins"] = plugins
    return options


def point_hash(table: Mapping[str, object], options: Mapping[str, object]) -> str:
    """A stable content hash of a scenario's results: its table (name, description aside),
    the options (``result_options``), the versions of ``HASHED_VERSIONS`` and ddxval's
    ``source_digest``; 32 hex digits of a SHA-256."""
    physics = {k: v for k, v in table.items() if k not in ("name", "description")}
    document = {"scenario": physics, "options": options, "versions": _versions()}
    text = json.dumps(document, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


@functools.cache
def _versions() -> dict[str, str]:
    """The versions of ``HASHED_VERSIONS`` and ddxval's source digest (read once: each look-up
    parses the metadata)."""
    versions = {}
    for package in HASHED_VERSIONS:
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = "unknown"
    versions["ddxval source"] = source_digest()
    return versions


def source_files(presentation: bool = False) -> dict[Path, str]:
    """The files of ``SOURCE_PACKAGES`` (``SOURCE_SUFFIXES``) that compute results, each with
    its name within its package, in a fixed order; with ``presentation``, those of
    ``PRESENTATION`` instead."""
    roots = {}
    for package in SOURCE_PACKAGES:
        spec = util.find_spec(package)
        if spec is not None and spec.submodule_search_locations:
            roots[package] = [Path(folder) for folder in spec.submodule_search_locations]
    shown = [folder / part for folder in roots.get("ddxval.compare", [])
             for part in PRESENTATION]  # fmt: skip
    found: dict[Path, str] = {}
    for package, folders in roots.items():
        for folder in folders:
            for path in sorted(folder.rglob("*")):
                presents = any(path.is_relative_to(place) for place in shown)
                wanted = path.suffix in SOURCE_SUFFIXES and "__pycache__" not in path.parts
                if wanted and presents == presentation and path.is_file():
                    found.setdefault(path.resolve(), f"{package}/{path.relative_to(folder)}")
    return found


@functools.cache
def source_digest(presentation: bool = False) -> str:
    """A SHA-256 (16 hex digits) of ddxval's own source that computes results (with
    ``presentation``: that presents them), ``source_files``: each file's name within its
    package and its bytes. Read once per process."""
    digest = hashlib.sha256()
    for path, name in source_files(presentation).items():
        digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]
