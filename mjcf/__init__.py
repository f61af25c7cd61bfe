"""The MuJoCo twin of the paper's robot: an MJCF model driven by MuJoCo's dcmotor actuators.

``build_model`` compiles the twin for any parameter set and options (``ddxval.mjcf.options``,
``mjcf/robot.xml`` edited through MjSpec); ``simulate`` runs one scenario with a step loop and
``simulate_batch`` many on ``mujoco.rollout``, both returning ``ddxval.Trajectory`` results
with identical numbers; ``SIMULATOR`` is the twin as a simulator of the suite
(``ddxval.simulator``), with Richardson extrapolation as its numerical uncertainty.

Known MuJoCo behaviour that shows in the results:
- soft normal contact: a resting wheel sinks by ~0.2 mm (default solref/solimp), and rolls about
  a point half-way into the penetration, so its rolling radius is r - sink/2 (extras
  ``sink*_m``, ``rolling_radius*_m``); the nominal-r slip is then w sink/2 > 0 without sliding;
- MuJoCo's convex contact model lets sliding contacts separate (normal velocity of order
  mu times the slip speed): a skidding wheel lifts and chatters, so N1, N2 fluctuate (down to 0
  at some samples) around m g / 2 while the friction force stays mu N;
- a cylinder or capsule wheel touches the floor at the two ends of its line contact
  (``ddxval.mjcf.contact_points``): turning, they slide forward and back by +-(w/2) omega
  (scrub), which slows the turn and, once they slide on the friction cone, triggers that
  chatter; the sphere (one contact point, the paper's model) is the default, the ellipsoid
  touches at the sphere's one point.
"""

from ddxval.mjcf.build import (
    MassProperties,
    build_model,
    build_spec,
    mass_properties,
    robot_xml_path,
)
from ddxval.mjcf.options import MujocoOptions
from ddxval.mjcf.simulate import (
    Plan,
    mujoco_options,
    plan_scenario,
    prepare,
    simulate,
    simulate_batch,
)
from ddxval.mjcf.simulator import SIMULATOR, MujocoSimulator

__all__ = [
    "SIMULATOR",
    "MassProperties",
    "MujocoOptions",
    "MujocoSimulator",
    "Plan",
    "build_model",
    "build_spec",
    "mass_properties",
    "mujoco_options",
    "plan_scenario",
    "prepare",
    "robot_xml_path",
    "simulate",
    "simulate_batch",
]
