"""Storage that switches: which storage element keeps the state, changed along a run.

Dependent storage takes its motion through the elements it is joined by (the point-mass
pendulum's x inertia through MTF:cos(theta) when the y inertia keeps the state, so the
equations divide by sin(theta)). Each choice of independent storage is singular somewhere; the
other choice is regular there. A ``Switcher`` holds the choices of one graph (the model as
derived, and one more per dependent element, derived with ``keep_states=[that element]``)
and, during a solve, an event per choice that fires when its health

    h(x) = min |d_i(x)| over the denominators d_i of its equations that vary

falls below ``SWITCH_RATIO`` times the health of the best other choice, evaluated at the same
physical state. At the event the state is carried over exactly: each state of the new choice
is an energy variable of the old one (a kept momentum, or a dependent element's p = I f from
the old equations' ``storage``), so the stored energy and the momenta are those of the same
configuration, and the solve continues with the new equations. The ratio of 1/2 gives a
hysteresis (switching back needs the new choice to become twice as poorly conditioned), so
choices do not chatter.

The denominators are compared as they are, in their own units; for dependent storage behind
modulated transformers they are moduli (or 1 + ratios of them) and compare naturally.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from bgmodel.codegen import Compiled
from bgmodel.equations import StateEquations
from bgmodel.expr import Expr, absolute, minimum, substitute


class Model(Protocol):
    """What is needed of a compiled model (``bgmodel.simulate.Model``)."""

    equations: StateEquations

    def function(self, name: str, outputs: Sequence[Expr]) -> Compiled: ...

SWITCH_RATIO = 0.5
MAX_SWITCHES = 100_000


def state_map(source: StateEquations, target: StateEquations) -> list[Expr]:
    """Each state of ``target`` as an expression in the states of ``source`` (same graph)."""
    graph = source.causality.graph if source.causality is not None else None
    states = {s.name: s.symbol for s in source.states}
    result = []
    for state in target.states:
        if state.kind == "integrator":
            result.append(states[state.name])
            continue
        energy = source.storage[state.element]  # p of an I, q of a C
        if state.kind in ("flow", "effort"):  # co-energy: f = p / I, e = q / C
            value = graph.elements[state.element].value  # type: ignore[union-attr]
            energy = energy / value
        result.append(energy)
    return result


def health(equations: StateEquations) -> Expr | None:
    """min |d| over the varying denominators of ``equations`` (None if there are none)."""
    varying = [absolute(d.expr) for d in equations.denominators if d.varies]
    if not varying:
        return None
    value = varying[0]
    for other in varying[1:]:
        value = minimum(value, other)
    return value


@dataclass
class _Pair:
    """From one choice to another: the other's states and health in this one's states."""

    target: int
    states: Compiled  # the target's states
    health: Compiled  # (own health, the target's health)


def float_healths(health: Compiled, t: float, x: list[float], p: list[object],
                   u: list[object]) -> tuple[float, float]:  # fmt: skip
    """The two healths at (t, x) on floats; NaN where the floats' arithmetic fails (a zero
    divisor, a root of a negative), as numpy's ignored errors gave."""
    try:
        own, other = health(t, x, p, u)
    except (ArithmeticError, ValueError):
        return math.nan, math.nan
    return float(own), float(other)


class Switcher:
    """The choices of independent storage of one graph, and how to move between them."""

    def __init__(self, models: list[Model]) -> None:
        self.models = models
        self.healths = [health(model.equations) for model in models]
        self._pairs: dict[int, list[_Pair]] = {}

    def pairs(self, i: int) -> list[_Pair]:
        """From choice ``i`` to each other choice, compiled on first use: a run that never
        switches needs the first choice's alone (compiling every choice's up front was most
        of the cost of a model's first solve)."""
        if i not in self._pairs:
            model, own = self.models[i], self.healths[i]
            pairs = []
            for j, other in enumerate(self.models):
                theirs = self.healths[j]
                if j == i or own is None or theirs is None:
                    continue
                mapped = state_map(model.equations, other.equations)
                symbols = [s.symbol for s in other.equations.states]
                (their_health,) = substitute([theirs], dict(zip(symbols, mapped, strict=True)))
                # health on Python floats: the solver evaluates it after every step, where
                # numpy's per-call overhead (an implicit law's Newton on arrays of one) was
                # most of a run's time
                pairs.append(_Pair(j, model.function(f"to_{j}", mapped),
                                   model.function(f"health_{j}", [own, their_health],
                                                  "scalar")))  # fmt: skip
            self._pairs[i] = pairs
        return self._pairs[i]

    def margin(self, i: int, t: float, x: np.ndarray, p: list[object], u: list[object]) -> float:
        """h_i(x) - SWITCH_RATIO * max over the others of their health: < 0 means switch.
        ``p`` and ``u`` are floats (the scalar flavour's arguments)."""
        best = -np.inf
        own = np.inf
        state = np.asarray(x, dtype=float).reshape(-1).tolist()
        with np.errstate(all="ignore"):
            for pair in self.pairs(i):
                h_own, h_other = float_healths(pair.health, t, state, p, u)
                own = float(h_own)
                best = max(best, float(h_other) if np.isfinite(h_other) else -np.inf)
        return own - SWITCH_RATIO * best if np.isfinite(best) else np.inf

    def switch(self, i: int, t: float, x: np.ndarray, p: list[object],
               u: list[object]) -> tuple[int, np.ndarray]:  # fmt: skip
        """The healthiest other choice at (t, x) and the state carried over into it."""
        best, chosen = -np.inf, None
        with np.errstate(all="ignore"):
            state = np.asarray(x, dtype=float).reshape(-1).tolist()
            for pair in self.pairs(i):
                _, h_other = float_healths(pair.health, t, state, p, u)
                if float(h_other) > best:
                    best, chosen = float(h_other), pair
        assert chosen is not None
        states = chosen.states(t, x, p, u)
        return chosen.target, np.array([float(v) for v in states])


__all__ = ["MAX_SWITCHES", "SWITCH_RATIO", "Switcher", "float_healths", "health", "state_map"]
