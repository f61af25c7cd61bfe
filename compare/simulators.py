"""The simulators the suite compares, by name: where they come from, and which are loaded.

A simulator is a ``ddxval.simulator.Simulator`` instance (or a class of one, instantiated
without arguments), found three ways:

- the **entry points** of the group ``ddxval.simulators`` (``name = "module:attribute"``) of
  every installed distribution, loaded the first time the simulators are asked for (one that
  fails to load is left out with a warning). The built-in
  ``reference`` and ``mujoco`` are declared the same way, in ddxval's own ``pyproject.toml``.
  With ``DDXVAL_DISABLE_PLUGIN_AUTOLOAD=1`` only ddxval's own load (name others explicitly);
- ``--simulator SPEC`` on ``ddxval run``, ``sweep``, ``check``, ``report`` and ``record``,
  ``SPEC`` being ``module:attribute`` (a module importable from the current directory or the
  Python path) or the name of an installed entry point (``load``);
- the environment variable ``DDXVAL_SIMULATORS``: SPECs separated by commas, loaded with the
  entry points, in every process (Dask workers included). The command line adds its
  ``--simulator`` SPECs to it, so that the worker processes it starts load them too; a sweep
  also sends them to every worker of a running cluster (``sweeps.cluster``).

Each has a name (its options table in scenario files is ``[scenario.<name>]``); the reference
comes first, the twin second, the others in the order they were loaded. ``provenance`` says
where each came from, at which version, with which source and default options: the run info,
the bundle and a sweep point's hash carry it, so that a changed plugin computes afresh.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import json
import os
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache
from importlib import import_module, metadata
from pathlib import Path

from ddxval.errors import ParameterError
from ddxval.simulator import Simulator

GROUP = "ddxval.simulators"
"""The entry-point group of simulators."""
SIMULATORS_VARIABLE = "DDXVAL_SIMULATORS"
"""Environment variable: simulator SPECs (``module:attribute`` or entry-point names), commas
between them, loaded in every process the first time its simulators are asked for."""
NO_AUTOLOAD_VARIABLE = "DDXVAL_DISABLE_PLUGIN_AUTOLOAD"
"""Environment variable: if set (non-empty), only ddxval's own entry points load by themselves."""
REFERENCE = "reference"
"""The simulator every other is compared against (the bond-graph reference)."""
TWIN = "mujoco"
"""The built-in twin: the simulator the error budget explains and regression bands default to."""
OWN_DISTRIBUTION = "ddxval"
"""ddxval's own simulators are versioned by ddxval's version (already in every hash)."""
HOW_TO_LOAD = (
    "a loaded simulator; load one with --simulator module:attribute (or an entry-point name), "
    f"{SIMULATORS_VARIABLE}=module:attribute, or by installing a package that declares it in "
    f"the entry-point group {GROUP}"
)
"""What messages about a simulator that is not loaded say to do."""

_REGISTRY: dict[str, Simulator] = {}
_PROVENANCE: dict[str, dict[str, str]] = {}
_SPECS: list[str] = []
_LOADED: list[bool] = []


def register(simulator: Simulator, origin: str = "register()") -> Simulator:
    """Add ``simulator`` to the suite (its name must be new, unless it is this very object,
    then nothing changes); ``origin`` says where it came from. Returns it."""
    name = getattr(simulator, "name", "")
    if not isinstance(name, str) or not name.isidentifier():
        raise ParameterError("name", name, "an identifier (letters, digits, '_')", "simulator")
    if _REGISTRY.get(name) is simulator:
        return simulator
    if name in _REGISTRY:
        raise ParameterError("name", name, "a name no registered simulator has", "simulator")
    _REGISTRY[name] = simulator
    _PROVENANCE[name] = _provenance_of(simulator, origin)
    return simulator


def unregister(name: str) -> None:
    """Remove a simulator (the reference stays)."""
    if name == REFERENCE:
        raise ParameterError("name", name, "a simulator other than the reference", "simulator")
    _REGISTRY.pop(name, None)
    _PROVENANCE.pop(name, None)


def registered() -> dict[str, Simulator]:
    """Every loaded simulator by name: the reference first, the twin second, then the others
    in the order they were loaded."""
    _load_installed()
    order = sorted(_REGISTRY, key=lambda n: (n != REFERENCE, n != TWIN))
    return {name: _REGISTRY[name] for name in order}


def simulator(name: str) -> Simulator:
    """The loaded simulator called ``name``."""
    _load_installed()
    if name not in _REGISTRY:
        raise ParameterError("simulator", name, HOW_TO_LOAD)
    return _REGISTRY[name]


def provenance(name: str) -> dict[str, str]:
    """Where simulator ``name`` came from (``origin``), its distribution and version, for one
    outside ddxval a digest of its module's source, and its default options (as JSON)."""
    return dict(_PROVENANCE[name])


@contextmanager
def registry_kept() -> Iterator[None]:
    """The registry as it is now is put back on exit: simulators registered, loaded or
    unregistered meanwhile are forgotten or back (for a caller that tries plugins for a while,
    as every test does through ``tests/conftest.py``)."""
    registry, provenance, specs, loaded = dict(_REGISTRY), dict(_PROVENANCE), _SPECS[:], _LOADED[:]
    try:
        yield
    finally:
        _REGISTRY.clear()
        _REGISTRY.update(registry)
        _PROVENANCE.clear()
        _PROVENANCE.update(provenance)
        _SPECS[:] = specs
        _LOADED[:] = loaded


def explicit_specs() -> list[str]:
    """The SPECs loaded with ``load`` in this process, in order (what workers must load)."""
    return list(_SPECS)


def load(spec: str, where: str = "--simulator") -> Simulator:
    """Load and register the simulator of ``spec``: ``module:attribute`` or an entry point's
    name. Loading one that is already loaded changes nothing.

    Raises:
        ParameterError: one line naming ``spec``: not importable, no such attribute or entry
            point, not a ``Simulator``, or a name another simulator has.
    """
    _load_installed()  # first, so that the order of the simulators is the same everywhere
    spec = spec.strip()
    if ":" in spec:
        found, origin = _import_attribute(spec, where), spec
    else:
        point = _entry_points().get(spec)
        if point is None:
            known = ", ".join(sorted(_entry_points())) or "none installed"
            allowed = f"module:attribute, or an entry point of {GROUP} ({known})"
            raise ParameterError(where, spec, allowed)
        found, origin = _load_entry_point(point, where), f"entry point {point.name} = {point.value}"
    simulator = register(_instance(found, spec, where), origin)
    if spec not in _SPECS:
        _SPECS.append(spec)
    return simulator


def load_environment() -> list[Simulator]:
    """Load the SPECs of ``DDXVAL_SIMULATORS`` (none if it is unset)."""
    specs = [s for s in os.environ.get(SIMULATORS_VARIABLE, "").split(",") if s.strip()]
    return [load(spec, SIMULATORS_VARIABLE) for spec in specs]


def export_to_environment(specs: list[str]) -> None:
    """Add ``specs`` to ``DDXVAL_SIMULATORS`` of this process, for the processes it starts."""
    current = [s for s in os.environ.get(SIMULATORS_VARIABLE, "").split(",") if s.strip()]
    os.environ[SIMULATORS_VARIABLE] = ",".join(current + [s for s in specs if s not in current])


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {point.name: point for point in metadata.entry_points(group=GROUP)}


def _load_entry_point(point: metadata.EntryPoint, where: str) -> object:
    try:
        return point.load()
    except Exception as error:
        allowed = f"an entry point that loads ({type(error).__name__}: {error})"
        raise ParameterError(where, f"{point.name} = {point.value}", allowed) from error


def _import_attribute(spec: str, where: str) -> object:
    module_name, _, attribute = spec.partition(":")
    if str(Path.cwd()) not in sys.path and "" not in sys.path:
        sys.path.append(str(Path.cwd()))  # a module beside the user, as `python -m` finds it
    try:
        module = import_module(module_name)
    except Exception as error:
        allowed = f"an importable module:attribute ({type(error).__name__}: {error})"
        raise ParameterError(where, spec, allowed) from error
    value: object = module
    for part in attribute.split("."):
        if not hasattr(value, part):
            raise ParameterError(where, spec, f"an attribute {module_name} has")
        value = getattr(value, part)
    return value


def _instance(found: object, spec: str, where: str) -> Simulator:
    if isinstance(found, type) and issubclass(found, Simulator):
        found = found()
    if not isinstance(found, Simulator):
        allowed = "a ddxval.simulator.Simulator instance (or subclass)"
        raise ParameterError(where, spec, f"{allowed}, not {type(found).__name__}")
    return found


def _provenance_of(simulator: Simulator, origin: str) -> dict[str, str]:
    module = type(simulator).__module__
    distribution = _distribution_of(module)
    record = {"origin": origin, "distribution": distribution, "version": _version(distribution)}
    if distribution != OWN_DISTRIBUTION:
        record["source"] = _source_digest(simulator)
    options_type = getattr(simulator, "options_type", None)
    if dataclasses.is_dataclass(options_type):
        defaults = dataclasses.asdict(options_type())  # type: ignore[operator]
        record["defaults"] = json.dumps(defaults, sort_keys=True, default=repr)
    return record


@cache
def _distributions() -> dict[str, list[str]]:
    return metadata.packages_distributions()


def _distribution_of(module: str) -> str:
    top = module.split(".")[0]
    names = _distributions().get(top, [])
    return names[0] if names else "none (not installed)"


def _version(distribution: str) -> str:
    try:
        return metadata.version(distribution)
    except (metadata.PackageNotFoundError, ValueError):
        return "unknown"


def _source_digest(simulator: Simulator) -> str:
    """The first 16 hex digits of the SHA-256 of the file defining the simulator's class."""
    try:
        path = inspect.getsourcefile(type(simulator))
        data = Path(path).read_bytes() if path else b""
    except (OSError, TypeError):
        data = b""
    return hashlib.sha256(data).hexdigest()[:16] if data else "unknown"


def _load_installed() -> None:
    """Once per process: register every entry point of the group (only ddxval's own with
    autoload disabled), then the SPECs of ``DDXVAL_SIMULATORS``."""
    if _LOADED:
        return
    _LOADED.append(True)
    only_own = bool(os.environ.get(NO_AUTOLOAD_VARIABLE, "").strip())
    points = _entry_points()
    for name in (REFERENCE, TWIN):
        if name not in points:
            raise RuntimeError(f"ddxval's built-in simulator {name!r} has no entry point in "
                               f"{GROUP}: reinstall ddxval (pip install -e .)")  # fmt: skip
    for point in points.values():
        own = point.dist is not None and point.dist.name == OWN_DISTRIBUTION
        if only_own and not own:
            continue
        try:
            found = _instance(_load_entry_point(point, GROUP), point.value, GROUP)
            register(found, f"entry point {point.name} = {point.value}")
        except ParameterError as error:  # e.g. a plugin whose engine is not installed here
            if point.name in (REFERENCE, TWIN) and own:
                raise
            warnings.warn(f"simulator plugin left out: {error}", stacklevel=2)
    load_environment()
