"""The shared vocabulary of ddxval: robot parameters, scenarios, voltage profiles, trajectories,
the simulator interface, and MuJoCo's soft contact in closed form.

Every simulator (``reference``, ``mjcf``) and the comparison suite (``compare``) import these;
nothing here imports a simulator.

The names below are loaded on first use (``lazy_loader``): importing one module of the package
(the ``ddxval`` command's entry point, ``ddxval.interrupts``, first of all) does not import
numpy and scipy with it.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submod_attrs={
        "errors": ["ParameterError", "SimulationError"],
        "parameters": ["PAPER_PARAMETERS", "RobotParameters"],
        "scenario": ["Scenario", "paper_scenario"],
        "simulator": ["Convergence", "Failure", "Simulator"],
        "soft_contact": ["SoftConstraint", "SoftContact", "soft_contact"],
        "trajectory": ["SERIES", "Trajectory"],
    },
)
