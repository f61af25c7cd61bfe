"""The bond-graph reference simulator: the seed paper's robot (Joshi et al., Fig. 2) built with
the ``bgmodel`` engine, with the paper's contact law and three others (``ddxval.reference.robot``).

``simulate_reference(scenario)`` returns a ``ddxval.Trajectory``; ``SIMULATOR`` is the reference
as a simulator of the comparison suite (``ddxval.simulator``); ``ddxval.reference.paper_figures``
redraws the paper's Figs. 2, 4, 5 and 6 from it.
"""

from ddxval.reference.options import CONTACT_LAWS, SOFT_EFFECTS, ReferenceOptions
from ddxval.reference.robot import GraphStructure, build_robot_graph, robot_model
from ddxval.reference.simulator import SIMULATOR, ReferenceSimulator, simulate_reference

__all__ = [
    "CONTACT_LAWS",
    "SIMULATOR",
    "SOFT_EFFECTS",
    "GraphStructure",
    "ReferenceOptions",
    "ReferenceSimulator",
    "build_robot_graph",
    "robot_model",
    "simulate_reference",
]
