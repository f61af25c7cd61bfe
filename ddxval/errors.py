"""Errors users can catch by name."""

from __future__ import annotations


class ParameterError(ValueError):
    """A parameter, scenario or option value outside its allowed range.

    The message names the field, the offending value and what is allowed.
    """

    def __init__(self, field: str, value: object, allowed: str, where: str = "") -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        self.where = where
        prefix = f"{where}: " if where else ""
        super().__init__(f"{prefix}{field} = {value!r} is invalid; allowed: {allowed}")


class ModelError(ParameterError):
    """A model file the software cannot represent: names the file, the element and why.

    A ``ParameterError``, so that commands refuse it as any invalid input (exit code 3).
    """

    def __init__(self, path: object, element: str, reason: str) -> None:
        ValueError.__init__(self, f"{path}: {element}: {reason}")
        self.field = element
        self.value = None
        self.allowed = reason
        self.where = str(path)


class SimulationError(RuntimeError):
    """A simulation that could not produce a trustworthy trajectory.

    Raised instead of returning a trajectory when a solver fails or a simulation goes unstable
    (NaN, simulator warnings). ``time_s`` is the simulated time at which it happened.
    """

    def __init__(self, simulator: str, time_s: float, reason: str) -> None:
        self.simulator = simulator
        self.time_s = time_s
        self.reason = reason
        super().__init__(f"{simulator} failed at t = {time_s:.6g} s: {reason}")
