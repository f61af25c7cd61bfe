"""The shared vocabulary of ddxval: robot parameters, scenarios, voltage profiles, trajectories,
the simulator interface, and MuJoCo's soft contact in closed form.

Every simulator (``reference``, ``mjcf``) and the comparison suite (``compare``) import these;
nothing here imports a simulator.
"""

from ddxval.errors import ParameterError, SimulationError
from ddxval.parameters import PAPER_PARAMETERS, RobotParameters
from ddxval.scenario import Scenario, paper_scenario
from ddxval.simulator import Convergence, Failure, Simulator
from ddxval.soft_contact import SoftConstraint, SoftContact, soft_contact
from ddxval.trajectory import SERIES, Trajectory

__all__ = [
    "PAPER_PARAMETERS",
    "SERIES",
    "Convergence",
    "Failure",
    "ParameterError",
    "RobotParameters",
    "Scenario",
    "SimulationError",
    "Simulator",
    "SoftConstraint",
    "SoftContact",
    "Trajectory",
    "paper_scenario",
    "soft_contact",
]
