"""The Drake twin of the paper's robot: a third simulator for the suite, installed as a plugin.

``pip install -e '.[drake]'`` (Python >= 3.12: Drake 1.58 ships no wheel for 3.11) installs
pydrake; the ``ddxval.simulators`` entry point ``drake`` names ``ddxval_drake.SIMULATOR``.
The import name is ``ddxval_drake``, a top-level package of its own: ``compare`` never imports
it, ``ddxval`` (which must import on 3.11 without Drake) does not contain it, and it cannot be
mistaken for Drake's own ``pydrake``.

The model (``build``), the run and its readout (``simulate``), the replica of Drake's discrete
step, its SAP problem and Newton iterations (``sap``), the simulator with its uncertainty from
the replica solved to round-off (``simulator``), Drake's contact and SAP solver in closed form
(``contact``: sink, rolling radius, creep, and the stopping tolerance behind the 0.17%
wheel-speed loss), and the budgets against the reference built on them: straight runs
(``budget``), turning runs (``turning``: side-slip, and SAP's stopping from the replica) and
Drake's own explanation in the suite (``explain``).
"""

from __future__ import annotations

import sys

if sys.version_info < (3, 12):
    raise ImportError(
        "Drake needs Python >= 3.12; this is Python "
        f"{sys.version_info.major}.{sys.version_info.minor} (Drake 1.58 has no wheel for it): "
        "use a Python 3.12 or 3.13 environment and pip install -e '.[drake]'"
    )
try:
    import pydrake  # noqa: F401
except ImportError as error:
    raise ImportError(
        "the Drake simulator needs pydrake, which is not installed: pip install -e '.[drake]'"
    ) from error

from ddxval_drake.options import DrakeOptions
from ddxval_drake.simulate import simulate
from ddxval_drake.simulator import SIMULATOR, DrakeSimulator

__all__ = ["SIMULATOR", "DrakeOptions", "DrakeSimulator", "simulate"]
