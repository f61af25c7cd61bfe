"""The simulators the suite compares, by name: the one place where a simulator is registered.

The built-in ones are the bond-graph reference (``reference``) and the MuJoCo twin (``mujoco``);
others are compared against ``REFERENCE``. Adding a simulator is writing one module with a
``ddxval.simulator.Simulator`` subclass and calling ``register`` with an instance of it: its
options table in scenario files (``[scenario.<name>]``), its results, curves, viewer entities
and report columns then follow from its name and label.
"""

from __future__ import annotations

from ddxval.errors import ParameterError
from ddxval.mjcf.simulator import SIMULATOR as MUJOCO
from ddxval.reference.simulator import SIMULATOR as BOND_GRAPH
from ddxval.simulator import Simulator

REFERENCE = BOND_GRAPH.name
"""The simulator every other is compared against."""
TWIN = MUJOCO.name
"""The built-in twin: the simulator the error budget explains and regression bands default to."""

_REGISTRY: dict[str, Simulator] = {}


def register(simulator: Simulator) -> Simulator:
    """Add ``simulator`` to the suite (its name must be new); returns it."""
    name = getattr(simulator, "name", "")
    if not isinstance(name, str) or not name.isidentifier():
        raise ParameterError("name", name, "an identifier (letters, digits, '_')", "simulator")
    if name in _REGISTRY:
        raise ParameterError("name", name, "a name no registered simulator has", "simulator")
    _REGISTRY[name] = simulator
    return simulator


def unregister(name: str) -> None:
    """Remove a simulator added with ``register`` (the reference stays)."""
    if name == REFERENCE:
        raise ParameterError("name", name, "a simulator other than the reference", "simulator")
    _REGISTRY.pop(name, None)


def registered() -> dict[str, Simulator]:
    """Every registered simulator by name, the reference first, then in registration order."""
    return dict(_REGISTRY)


def simulator(name: str) -> Simulator:
    """The registered simulator called ``name``."""
    if name not in _REGISTRY:
        raise ParameterError("simulator", name, "one of " + ", ".join(map(repr, _REGISTRY)))
    return _REGISTRY[name]


register(BOND_GRAPH)
register(MUJOCO)
