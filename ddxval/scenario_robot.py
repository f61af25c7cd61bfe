"""A user's own robot in a scenario: what both simulators are built from.

A scenario whose file names ``robot = "FILE"`` carries a ``ScenarioRobot``: the robot record
the reference is built from (``ddxval.robot_file.Robot``, read by ``ddxval import-mjcf`` from an
MJCF, or from a robot file), and for an MJCF the file's own text, which the twin runs as
written. Its content, not where it was read, is what results depend on: two scenarios whose
robots read alike but whose files differ (a comment, a visual geom) hash apart, since the twin
runs the text.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cached_property

from ddxval.errors import ParameterError
from ddxval.robot_file import Robot


@dataclass(frozen=True)
class ScenarioRobot:
    """A user's robot, as a scenario carries it.

    Attributes:
        robot: the robot's numbers, in its own frame (``ddxval.robot_file``).
        mjcf_xml: the MJCF text the twin runs as written: the user's own, or for a robot file
            the one ``ddxval.mjcf.robot_build`` writes from ``robot``.
        source: the file the scenario named, as written there (for messages and reports).
        robot_file: whether it was read from a robot file (its numbers, not its MJCF, are then
            the source: a scenario may change them).
    """

    robot: Robot
    mjcf_xml: str
    source: str = ""
    robot_file: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.robot, Robot):
            raise ParameterError("robot", self.robot, "a Robot record", "scenario robot")
        if not isinstance(self.mjcf_xml, str) or not self.mjcf_xml or not isinstance(
                self.source, str):  # fmt: skip
            raise ParameterError("robot", self.source, "MJCF text and a source name", "robot")

    @cached_property
    def content_hash(self) -> str:
        """A SHA-256 of what results depend on: the robot's numbers and the MJCF text (computed
        once: caches and batches hash the robot at every look-up)."""
        text = repr(self.robot.__class__) + repr(_numbers(self.robot)) + "\0" + self.mjcf_xml
        return hashlib.sha256(text.encode()).hexdigest()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ScenarioRobot):
            return NotImplemented
        return self.content_hash == other.content_hash

    def __hash__(self) -> int:
        return hash(self.content_hash)


def _numbers(robot: Robot) -> tuple[object, ...]:
    """The robot's fields but its ``source`` (where it was read does not change its physics),
    its MuJoCo options sorted (a dict is not hashable, and its order is the file's)."""
    fields = dict(vars(robot))
    fields.pop("source")
    fields["mujoco"] = tuple(sorted(robot.mujoco.items()))
    return tuple(sorted(fields.items()))
