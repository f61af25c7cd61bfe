"""The shared vocabulary of ddxval: robot parameters, scenarios, voltage profiles, trajectories.

Both simulators (``bgmodel``, ``mjcf``) and the comparison suite (``compare``) import these;
nothing here imports a simulator.
"""

from ddxval.errors import ParameterError, SimulationError
from ddxval.parameters import PAPER_PARAMETERS, RobotParameters
from ddxval.scenario import MujocoOptions, ReferenceOptions, Scenario, paper_scenario
from ddxval.trajectory import SERIES, Trajectory

__all__ = [
    "PAPER_PARAMETERS",
    "SERIES",
    "MujocoOptions",
    "ParameterError",
    "ReferenceOptions",
    "RobotParameters",
    "Scenario",
    "SimulationError",
    "Trajectory",
    "paper_scenario",
]
