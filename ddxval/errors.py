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
