"""Motor voltage profiles U(t): constant, step, ramp, piecewise-linear table, sine.

Each profile is a frozen dataclass, validated on construction, and callable on a float or a
numpy array of times in seconds, returning volts of the same shape (a float for a float, with
no array made: a solver asks for one time at a time). ``breakpoints_s`` lists the
times where the profile or its slope jumps, so ODE solvers can restart there instead of
stepping blindly across a discontinuity.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ddxval.errors import ParameterError


def _check_finite(name: str, value: float, where: str) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(name, value, "a finite real number", where)


class VoltageProfile(Protocol):
    """A terminal-voltage history U(t) in volts."""

    def __call__(self, t_s: ArrayLike) -> NDArray[np.float64]: ...

    @property
    def breakpoints_s(self) -> tuple[float, ...]: ...


@dataclass(frozen=True)
class Constant:
    """U(t) = voltage_V."""

    voltage_V: float

    def __post_init__(self) -> None:
        _check_finite("voltage_V", self.voltage_V, "constant voltage")

    def __call__(self, t_s: ArrayLike) -> NDArray[np.float64]:
        if isinstance(t_s, float):
            return float(self.voltage_V)  # type: ignore[return-value]
        return np.full(np.shape(t_s), float(self.voltage_V))

    def derivative(self) -> Constant:
        """dU/dt = 0, V/s."""
        return Constant(0.0)

    @property
    def breakpoints_s(self) -> tuple[float, ...]:
        return ()


@dataclass(frozen=True)
class Step:
    """U = before_V for t < time_s, after_V from time_s on."""

    before_V: float
    after_V: float
    time_s: float

    def __post_init__(self) -> None:
        for name in ("before_V", "after_V"):
            _check_finite(name, getattr(self, name), "step voltage")
        _check_finite("time_s", self.time_s, "step voltage")
        if self.time_s < 0:
            raise ParameterError("time_s", self.time_s, ">= 0", "step voltage")

    def __call__(self, t_s: ArrayLike) -> NDArray[np.float64]:
        if isinstance(t_s, float):
            return float(self.before_V if t_s < self.time_s else self.after_V)  # type: ignore[return-value]
        t = np.asarray(t_s, dtype=float)
        return np.where(t < self.time_s, float(self.before_V), float(self.after_V))

    def derivative(self) -> Constant:
        """Refused unless the step is none: dU/dt is an impulse at time_s."""
        if self.after_V != self.before_V:
            raise ValueError(f"a step's derivative is an impulse at t = {self.time_s} s; "
                             "give a ramp instead")  # fmt: skip
        return Constant(0.0)

    @property
    def breakpoints_s(self) -> tuple[float, ...]:
        return (float(self.time_s),)


@dataclass(frozen=True)
class PiecewiseLinear:
    """Linear interpolation through (times_s[i], voltages_V[i]); held constant outside the table."""

    times_s: tuple[float, ...]
    voltages_V: tuple[float, ...]

    def __post_init__(self) -> None:
        where = "piecewise-linear voltage"
        object.__setattr__(self, "times_s", tuple(self.times_s))
        object.__setattr__(self, "voltages_V", tuple(self.voltages_V))
        if len(self.times_s) < 1:
            raise ParameterError("times_s", self.times_s, "at least one point", where)
        if len(self.times_s) != len(self.voltages_V):
            raise ParameterError(
                "voltages_V", self.voltages_V, f"{len(self.times_s)} values, one per time", where
            )
        for i, (t, u) in enumerate(zip(self.times_s, self.voltages_V, strict=True)):
            _check_finite(f"times_s[{i}]", t, where)
            _check_finite(f"voltages_V[{i}]", u, where)
        if self.times_s[0] < 0:
            raise ParameterError("times_s[0]", self.times_s[0], ">= 0", where)
        for i in range(1, len(self.times_s)):
            if not self.times_s[i] > self.times_s[i - 1]:
                raise ParameterError(
                    f"times_s[{i}]",
                    self.times_s[i],
                    f"strictly increasing times (> times_s[{i - 1}] = {self.times_s[i - 1]})",
                    where,
                )

    def __call__(self, t_s: ArrayLike) -> NDArray[np.float64]:
        if isinstance(t_s, float):  # np.interp's own formula, on floats
            times, values = self.times_s, self.voltages_V
            i = bisect.bisect_right(times, t_s)
            if i == 0 or i == len(times):
                return float(values[0 if i == 0 else -1])  # type: ignore[return-value]
            slope = (values[i] - values[i - 1]) / (times[i] - times[i - 1])
            return float(slope * (t_s - times[i - 1]) + values[i - 1])  # type: ignore[return-value]
        return np.interp(np.asarray(t_s, dtype=float), self.times_s, self.voltages_V)

    @property
    def breakpoints_s(self) -> tuple[float, ...]:
        return tuple(float(t) for t in self.times_s)

    def derivative(self) -> Slopes:
        """dU/dt, V/s: the slope of each segment, 0 outside the table."""
        t, u = np.array(self.times_s), np.array(self.voltages_V)
        return Slopes(self.times_s, tuple(float(s) for s in np.diff(u) / np.diff(t)))


@dataclass(frozen=True)
class Slopes:
    """A piecewise-constant rate, V/s: slopes_V_per_s[i] on [times_s[i], times_s[i+1]), 0
    outside (the derivative of a ``PiecewiseLinear``)."""

    times_s: tuple[float, ...]
    slopes_V_per_s: tuple[float, ...]

    def __call__(self, t_s: ArrayLike) -> NDArray[np.float64]:
        t = np.asarray(t_s, dtype=float)
        index = np.searchsorted(self.times_s, t, side="right") - 1
        inside = (index >= 0) & (index < len(self.slopes_V_per_s))
        slopes = np.array((*self.slopes_V_per_s, 0.0))
        return np.where(inside, slopes[np.clip(index, 0, len(self.slopes_V_per_s))], 0.0)

    @property
    def breakpoints_s(self) -> tuple[float, ...]:
        return tuple(float(t) for t in self.times_s)


def Ramp(start_V: float, end_V: float, start_s: float, end_s: float) -> PiecewiseLinear:
    """U = start_V until start_s, then linear to end_V at end_s, then end_V."""
    if not end_s > start_s:
        raise ParameterError("end_s", end_s, f"> start_s = {start_s}", "ramp voltage")
    return PiecewiseLinear((start_s, end_s), (start_V, end_V))


@dataclass(frozen=True)
class Sine:
    """U(t) = offset_V + amplitude_V * sin(2*pi*frequency_Hz*t + phase_rad)."""

    offset_V: float
    amplitude_V: float
    frequency_Hz: float
    phase_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("offset_V", "amplitude_V", "frequency_Hz", "phase_rad"):
            _check_finite(name, getattr(self, name), "sine voltage")
        if self.frequency_Hz <= 0:
            raise ParameterError("frequency_Hz", self.frequency_Hz, "> 0", "sine voltage")

    def __call__(self, t_s: ArrayLike) -> NDArray[np.float64]:
        if isinstance(t_s, float):
            phase = 2.0 * math.pi * self.frequency_Hz * t_s + self.phase_rad
            return self.offset_V + self.amplitude_V * math.sin(phase)  # type: ignore[return-value]
        t = np.asarray(t_s, dtype=float)
        phase = 2.0 * np.pi * self.frequency_Hz * t + self.phase_rad
        return self.offset_V + self.amplitude_V * np.sin(phase)

    def derivative(self) -> Sine:
        """dU/dt = A 2 pi f cos(2 pi f t + phase), V/s: a sine a quarter turn ahead."""
        w = 2.0 * np.pi * self.frequency_Hz
        return Sine(0.0, self.amplitude_V * w, self.frequency_Hz, self.phase_rad + 0.5 * np.pi)

    @property
    def breakpoints_s(self) -> tuple[float, ...]:
        return ()
