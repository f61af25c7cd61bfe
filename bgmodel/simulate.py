"""Numerical simulation of derived state equations with ``scipy.integrate.solve_ivp``.

``compile_model`` turns ``StateEquations`` into a ``Model`` with fast right-hand sides (and an
analytic Jacobian for stiff solvers, compiled once per model); ``simulate`` integrates it and
returns a ``SimulationResult`` that reads any bond, element, signal or state by name. A batch
of scenarios is one solve: give any parameter or input as an array of shape (k,) (or initial
states of shape (n, k)); states then carry a trailing batch axis.

Unbatched solves run the right-hand side on Python floats (numpy's per-call overhead dominates
small systems), and a long one as machine code (``bgmodel.native``: the same values, bit for
bit; ``BGMODEL_NATIVE=0`` in the environment keeps Python); parameter-only sub-expressions are
computed once per solve.

Where the state equations divide by an expression of the states (a modulated transformer
inverted to give a dependent storage element its flow, a state-dependent pivot), the solve
watches it: if it falls to zero along the run, the reduction is singular there and ``simulate``
raises ``SingularReductionError`` with the time and the elements, instead of returning a
quietly wrong answer. Where that division comes from dependent storage and another choice of
independent storage exists, the solve switches to it before the denominator gets small and
switches back as needed (``bgmodel.switching``), carrying the state over exactly.

A right-hand side that turns NaN or infinite raises ``DomainError`` naming the law that left
its domain (``bgmodel.domain``); Newton-solved loops that fail raise ``ImplicitSolveError``.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache, cached_property
from typing import Literal, Protocol, get_args

import numpy as np
import scipy.sparse
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import BDF, DOP853, LSODA, RK23, RK45, OdeSolver, Radau, solve_ivp

from bgmodel.codegen import Compiled, Flavour, compile_function
from bgmodel.domain import domain_error
from bgmodel.equations import Denominator, StateEquations, derive_equations, input_rate_name
from bgmodel.errors import (
    BondGraphError,
    ImplicitSolveError,
    SimulationFailedError,
    SingularReductionError,
)
from bgmodel.expr import ZERO, Expr, NoDerivativeError, jacobian, substitute
from bgmodel.native import NativeFunction, native_function
from bgmodel.switching import MAX_SWITCHES, Switcher, state_map

Array = NDArray[np.float64]
InputValue = float | ArrayLike | Callable[[float], float | Array]


class DifferentiableInput(Protocol):
    """An input that can give its own time derivative (e.g. a voltage profile): a function of
    time (float or array of times) with ``derivative()`` returning du/dt as another input
    value (a number, a function of time, or again a ``DifferentiableInput``). A source
    imposing the motion of dependent storage needs the derivative of its input."""

    def __call__(self, t: ArrayLike) -> float | Array: ...

    def derivative(self) -> object: ...
IMPLICIT_METHODS = ("Radau", "BDF", "LSODA")
JacobianSource = Literal["analytic", "estimated"]
"""Where an implicit method's Jacobian comes from (``simulate``'s ``jacobian``)."""
CACHE_SIZE = 64
"""Compiled functions a model keeps (``Model.cached``): the right-hand sides, Jacobians and
watches of a solve are a handful; the rest are outputs evaluated on results."""
RECORDED_STEPS = 1024
"""Steps' ends an unbatched solve keeps before it checks their denominators (``_Watch.record``):
enough that numpy's cost per call is shared, few enough that a long run's memory stays small."""
NATIVE_MIN_LINES = 120
"""Generated lines of an unbatched right-hand side's evaluate step from which it runs as
machine code. Measured (``benchmarks/bench_native.py``): Python costs about 1.5 µs a call and
0.13 µs a line, a call into machine code 1.6 to 3 µs, its compilation about 3 ms and 0.035 ms a
line; at 120 lines a solve of 500 calls repays it, and the budget's solves make a thousand or
more."""
SINGULAR_FLOOR = 1.5e-8
"""A watched denominator below this fraction of its initial size counts as singular
(about the square root of machine precision: past it, half the digits of what it divides
are lost)."""


@dataclass
class Model:
    """Compiled state equations: the right-hand side and friends, ready for solvers.

    Attributes:
        equations: what was compiled.
        state_names, parameter_names, input_names: the argument order of compiled functions.
        rhs: dx/dt as ``rhs(t, x, p, u) -> tuple`` (numpy flavour: floats or arrays).
    """

    equations: StateEquations
    state_names: list[str] = field(init=False)
    parameter_names: list[str] = field(init=False)
    input_names: list[str] = field(init=False)

    def __post_init__(self) -> None:
        eq = self.equations
        self.state_names = [s.name for s in eq.states]
        self.parameter_names = list(eq.parameters)
        self.input_names = list(eq.inputs)
        self._cache: OrderedDict[tuple[object, ...], Compiled] = OrderedDict()
        self._jacobians: dict[tuple[bool, Flavour], tuple[list[tuple[int, int]], Compiled]] = {}
        self._jacobian_exprs: dict[bool, tuple[list[tuple[int, int]], list[Expr]]] = {}
        self._native: dict[bool, NativeFunction | None] = {}
        self._switcher: Switcher | bool | None = False  # False: not looked for yet

    @cached_property
    def rhs(self) -> Compiled:
        """dx/dt, compiled on first use: a switcher's other choices of storage are models
        too, and most are never solved."""
        return self.function("rhs", self.equations.derivatives)

    def function(
        self, name: str, outputs: Sequence[Expr], flavour: Flavour = "numpy"
    ) -> Compiled:
        """Compile ``outputs`` as ``f(t, x, p, u) -> tuple`` with this model's argument order."""
        return compile_function(
            name, outputs, self.state_names, self.parameter_names, self.input_names, flavour
        )

    def cached(self, name: str, outputs: Sequence[Expr], flavour: Flavour = "numpy") -> Compiled:
        """Like ``function``, compiled once per distinct list of outputs and kept, up to
        ``CACHE_SIZE`` of them (the least recently used is dropped first: a long session
        evaluating many different expressions does not grow without bound)."""
        key = (name, flavour, *outputs)
        compiled = self._cache.get(key)
        if compiled is None:
            compiled = self._cache[key] = self.function(name, outputs, flavour)
            while len(self._cache) > CACHE_SIZE:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
        return compiled

    def switcher(self) -> Switcher | None:
        """The choices of independent storage to switch between along a run: this model and
        one per dependent storage element kept instead (derived once, with the same options);
        None if the equations divide by nothing that varies or no other choice exists."""
        if self._switcher is False:
            eq = self.equations
            self._switcher = None
            graph = eq.causality.graph if eq.causality is not None else None
            if graph is not None and eq.dependent and any(d.varies for d in eq.denominators):
                choices = [self]
                kept = {s.element for s in eq.states}
                for name in eq.dependent:
                    try:
                        other = derive_equations(
                            graph, keep_states=[name],
                            resistor_causality=eq.options.get("resistor_causality"),  # type: ignore[arg-type]
                            variables=eq.options.get("variables", "energy"),  # type: ignore[arg-type]
                        )  # fmt: skip
                    except BondGraphError:
                        continue
                    elements = {s.element for s in other.states}
                    same_arguments = (list(other.parameters) == self.parameter_names
                                      and list(other.inputs) == self.input_names)  # fmt: skip
                    if elements != kept and same_arguments and all(
                        elements != {s.element for s in c.equations.states} for c in choices
                    ):
                        choices.append(Model(other))
                if len(choices) > 1:
                    self._switcher = Switcher(choices)
        return self._switcher  # type: ignore[return-value]

    def right_hand_side(self, energy: bool, flavour: Flavour) -> Compiled:
        """dx/dt, with ``energy`` followed by each source's and each resistor's power."""
        eq = self.equations
        outputs = list(eq.derivatives)
        if energy:
            outputs += [*eq.source_power.values(), *eq.dissipated_power.values()]
        return self.cached("rhs_energy" if energy else "rhs", outputs, flavour)

    def native_right_hand_side(self, energy: bool) -> NativeFunction | None:
        """The scalar ``right_hand_side`` as machine code, compiled once per model; None where
        it is shorter than ``NATIVE_MIN_LINES``, cannot be translated (a user's function),
        llvmlite is missing or the environment says ``BGMODEL_NATIVE=0``."""
        if os.environ.get("BGMODEL_NATIVE", "1") == "0":
            return None
        if energy not in self._native:
            scalar = self.right_hand_side(energy, "scalar")
            long = scalar.evaluate_lines >= NATIVE_MIN_LINES
            self._native[energy] = native_function(scalar) if long else None
        return self._native[energy]

    def jacobian_entries(
        self, energy: bool = False, flavour: Flavour = "numpy"
    ) -> tuple[list[tuple[int, int]], Compiled]:
        """Structurally non-zero entries (i, j) of d(dx_i/dt)/dx_j and a function computing them
        (compiled once per model). Raises NoDerivativeError for a function without derivative.

        With ``energy``, the rows of the energy quadratures (source and resistor powers) follow
        the state rows; no expression depends on a quadrature, so their columns are zero.
        """
        key = (bool(energy), flavour)
        if key not in self._jacobians:
            if energy not in self._jacobian_exprs:  # both flavours compile the same derivatives
                self._jacobian_exprs[energy] = self._jacobian_structure(energy)
            entries, values = self._jacobian_exprs[energy]
            self._jacobians[key] = (entries, self.function("jacobian", values, flavour))
        return self._jacobians[key]

    def _jacobian_structure(self, energy: bool) -> tuple[list[tuple[int, int]], list[Expr]]:
        eq = self.equations
        rows = list(eq.derivatives)
        if energy:
            rows += [*eq.source_power.values(), *eq.dissipated_power.values()]
        entries: list[tuple[int, int]] = []
        values: list[Expr] = []
        for i, row in enumerate(jacobian(rows, [s.symbol for s in eq.states])):
            for j, dij in enumerate(row):
                if dij is not ZERO:
                    entries.append((i, j))
                    values.append(dij)
        return entries, values


def _translate(exprs: Sequence[Expr], first: StateEquations,
               other: StateEquations) -> list[Expr]:  # fmt: skip
    """Expressions of ``first``'s states as ``other``'s: a named output (bond variable,
    signal, storage, energy, power) becomes the other's own expression of it, anything else
    has the first's states substituted by their expressions in the other's."""
    named: dict[Expr, Expr] = {}
    for ours, theirs in ((first.efforts, other.efforts), (first.flows, other.flows),
                         (first.signals, other.signals), (first.storage, other.storage),
                         (first.source_power, other.source_power),
                         (first.dissipated_power, other.dissipated_power)):  # fmt: skip
        for key, value in ours.items():
            named.setdefault(value, theirs[key])
    for key, value in first.stored_energy.items():
        if value is not None and other.stored_energy.get(key) is not None:
            named.setdefault(value, other.stored_energy[key])  # type: ignore[arg-type]
    mapping = dict(zip([s.symbol for s in first.states], state_map(other, first), strict=True))
    rest = [e for e in exprs if e not in named]
    substituted = dict(zip(rest, substitute(rest, mapping), strict=True))
    return [named[e] if e in named else substituted[e] for e in exprs]


def compile_model(equations: StateEquations) -> Model:
    """Compile ``equations`` to numeric code."""
    return Model(equations)


@dataclass
class BondValues:
    """One bond's effort, flow and power (effort * flow, positive along the half-arrow)."""

    effort: Array
    flow: Array

    @property
    def power(self) -> Array:
        return self.effort * self.flow


@dataclass(frozen=True)
class InputSignal:
    """An input as validated for one solve: a constant (float or array of shape (k,)) or a
    function of time; ``vectorised`` says whether the function takes an array of times."""

    name: str
    value: object
    vectorised: bool = True

    def at(self, t: float) -> object:
        """The input's value at time t."""
        return self.value(t) if callable(self.value) else self.value  # type: ignore[operator]

    def on_grid(self, t: Array) -> object:
        """The input's values at every time of ``t`` (shape (n_t,), or constant)."""
        if not callable(self.value):
            return self.value
        if self.vectorised:
            return self.value(t)
        return np.array([self.value(float(ti)) for ti in t]).T


@dataclass
class SimulationResult:
    """The outcome of ``simulate``, in the manner of ``solve_ivp``'s result.

    Attributes:
        t: output times, shape (n_t,).
        y: states, shape (n_states, n_t), or (n_states, k, n_t) for a batch of k.
        state_names: names of the rows of ``y``.
        success, status, message: the solver's verdict (see ``raise_for_status``).
        nfev, njev, nlu: solver work counters (summed over restarts at breakpoints).
        energy_in: per source, energy delivered since t0, J, same shape as a state row
            (only with ``energy=True``).
        dissipated: per resistor, energy dissipated since t0, J (only with ``energy=True``).
        switched: the stretches of output times solved with another choice of independent
            storage (``switch_storage``): their slice of ``t``, that choice's model and its
            states there. ``y`` holds the first choice's states throughout; outputs on those
            stretches are evaluated with the other choice's own equations.

    Read values by name with ``state``, ``effort``, ``flow``, ``power`` and ``signal``.
    """

    t: Array
    y: Array
    state_names: list[str]
    success: bool
    status: int
    message: str
    nfev: int
    njev: int
    nlu: int
    model: Model
    parameters: tuple[object, ...]
    inputs: tuple[InputSignal, ...]
    energy_in: dict[str, Array] = field(default_factory=dict)
    dissipated: dict[str, Array] = field(default_factory=dict)
    switched: list[tuple[slice, Model, Array]] = field(default_factory=list)

    def raise_for_status(self) -> SimulationResult:
        """Raise SimulationFailedError (time reached, reason) if the solve failed or went
        non-finite."""
        if not self.success or not np.all(np.isfinite(self.y)):
            reached = float(self.t[-1]) if self.t.size else float("nan")
            raise SimulationFailedError(reached, self.message or "non-finite state")
        return self

    def evaluate(self, exprs: Sequence[Expr]) -> list[Array]:
        """Values of expressions (in states, parameters, inputs, t) at every output time."""
        function = self.model.cached("evaluate", exprs)
        c = function.prepare(self.parameters)
        batched = self.y.ndim == 3
        if not batched:
            u = [signal.on_grid(self.t) for signal in self.inputs]
            with np.errstate(all="ignore") if self.switched else contextlib.nullcontext():
                values = function.evaluate(self.t, self.y, c, u)
            out = [np.broadcast_to(np.asarray(v, float), self.t.shape).copy() for v in values]
            for where, other, states in self.switched:
                translated = _translate(exprs, self.model.equations, other.equations)
                times = self.t[where]
                there = other.cached("evaluate", translated)(
                    times, states[: len(other.state_names)], self.parameters,
                    [signal.on_grid(times) for signal in self.inputs])  # fmt: skip
                for o, v in zip(out, there, strict=True):
                    o[where] = v
            return out
        shape = self.y.shape[1:]
        out = [np.empty(shape) for _ in exprs]
        for j, t in enumerate(self.t):
            u = [signal.at(t) for signal in self.inputs]
            for o, v in zip(out, function.evaluate(t, self.y[:, :, j], c, u), strict=True):
                o[:, j] = v
        return out

    # -- by name ---------------------------------------------------------------------------

    def state(self, name: str) -> Array:
        """A state's history by state name (``p_m``, ``theta``), or a storage element's energy
        variable by element name (``m``: its momentum; also for dependent storage)."""
        if name in self.state_names:
            return self.y[self.state_names.index(name)]
        storage = self.model.equations.storage
        if name in storage:
            return self.evaluate([storage[name]])[0]
        raise KeyError(
            f"no state or storage element {name!r}; states are {', '.join(self.state_names)}"
            f"; storage elements are {', '.join(storage) or 'none'}"
        )

    def effort(self, name: str) -> Array:
        """Effort on a bond, by bond name or by the name of a one-port element (its bond) or
        of a 0-junction (its common effort)."""
        return self.evaluate([self.model.equations.efforts[self._bond(name, "effort")]])[0]

    def flow(self, name: str) -> Array:
        """Flow on a bond, by bond name or by the name of a one-port element (its bond) or of a
        1-junction (its common flow)."""
        return self.evaluate([self.model.equations.flows[self._bond(name, "flow")]])[0]

    def power(self, name: str) -> Array:
        """Power along a bond's half-arrow (effort * flow), named as for ``effort``; for a
        source, the power it delivers, for a resistor (also Re), the power it dissipates."""
        eq = self.model.equations
        for powers in (eq.source_power, eq.dissipated_power):
            if name in powers:
                return self.evaluate([powers[name]])[0]
        bond = self._bond(name, "power")
        return self.evaluate([eq.efforts[bond] * eq.flows[bond]])[0]

    def signal(self, name: str) -> Array:
        """A detector's signal by detector name."""
        signals = self.model.equations.signals
        if name not in signals:
            raise KeyError(f"no detector {name!r}; detectors are {', '.join(signals) or 'none'}")
        return self.evaluate([signals[name]])[0]

    def _bond(self, name: str, what: str) -> str:
        eq = self.model.equations
        graph = eq.causality.graph if eq.causality else None
        if graph is not None and name in graph.elements:
            element = graph.elements[name]
            bonds = graph.bonds_of(name)
            common = {"effort": "0", "flow": "1"}.get(what)
            if len(bonds) == 1 or element.kind == common:
                return bonds[0].name
            names = ", ".join(b.name for b in bonds)
            raise KeyError(
                f"{element.label} has {len(bonds)} bonds with different {what}s; name the bond "
                f"({names})"
            )
        if name in eq.efforts:
            return name
        raise KeyError(f"no element or bond named {name!r}")

    def bond_values(self) -> dict[str, BondValues]:
        """Every bond's effort, flow and power at the output times."""
        eq = self.model.equations
        names = list(eq.efforts)
        values = self.evaluate([*eq.efforts.values(), *eq.flows.values()])
        n = len(names)
        return {b: BondValues(values[i], values[n + i]) for i, b in enumerate(names)}

    def stored_energy(self) -> Array:
        """Total energy stored in all storage elements at the output times, J."""
        energies = self.model.equations.stored_energy
        missing = [name for name, e in energies.items() if e is None]
        if missing:
            raise ValueError(f"no energy function for nonlinear storage {', '.join(missing)}")
        return np.sum(self.evaluate([e for e in energies.values() if e is not None]), axis=0)

    def energy_balance_error(self) -> Array:
        """Source energy in - (stored energy change + dissipated energy), J: ~0 if all is right."""
        if not self.energy_in and not self.dissipated:
            raise ValueError("simulate(..., energy=True) is needed for the energy balance")
        stored = self.stored_energy()
        change = stored - stored[..., :1]
        energy_in = sum(self.energy_in.values(), np.zeros_like(change))
        dissipated = sum(self.dissipated.values(), np.zeros_like(change))
        return energy_in - change - dissipated


def simulate(
    model: Model | StateEquations,
    t_span: tuple[float, float],
    *,
    x0: ArrayLike | Mapping[str, float] | None = None,
    parameters: Mapping[str, ArrayLike] | None = None,
    inputs: Mapping[str, InputValue] | None = None,
    t_eval: ArrayLike | None = None,
    method: str = "RK45",
    rtol: float = 1e-6,
    atol: float = 1e-9,
    max_step: float = np.inf,
    breakpoints: Sequence[float] = (),
    energy: bool = False,
    switch_storage: bool = True,
    jacobian: JacobianSource = "analytic",
) -> SimulationResult:
    """Integrate a model over ``t_span``.

    Args:
        model: compiled model (or equations, compiled here).
        t_span: (t0, t_end), s.
        x0: initial states: an array of shape (n,) or (n, k), or a mapping name -> value;
            missing states take the graph's initial values.
        parameters: overrides of parameter values (floats, or arrays of shape (k,) for a batch).
        inputs: input signals by name: functions u(t) returning a float or shape (k,), or
            constants; sources' defaults apply where not given. Each is checked here, at t0.
        t_eval: output times (default: the solver's own steps; with breakpoints, required).
        method, rtol, atol, max_step: passed to ``solve_ivp``; implicit methods get the
            analytic Jacobian (sparse, block-diagonal for a batch), or finite differences when a
            user function has no derivative (or ``jacobian`` says so).
        breakpoints: times where inputs jump; the solver restarts there.
        energy: also integrate each source's delivered and each resistor's dissipated energy.
        switch_storage: where the equations divide by an expression of the states through
            dependent storage, switch which storage keeps the state when another choice is
            better conditioned (``bgmodel.switching``; not for batches). Off, such a run stops
            with SingularReductionError where the denominator vanishes.
        jacobian: for implicit methods, "analytic" (the equations differentiated and compiled,
            once per model: its symbolic work can cost more than a short solve) or "estimated"
            (the solver's own finite differences, one right-hand side per state each time it
            needs a Jacobian: cheaper where a model is solved once and its Jacobians are few).

    Raises:
        SingularReductionError: a watched denominator of the state equations reached zero.
    """
    if isinstance(model, StateEquations):
        model = compile_model(model)
    if jacobian not in get_args(JacobianSource):
        raise ValueError(f"jacobian must be one of {get_args(JacobianSource)}, got {jacobian!r}")
    run = _Run(model, t_span, x0, parameters, inputs, method, energy, switch_storage, jacobian)
    edges, t_out = _edges_and_samples(run.t0, run.t_end, breakpoints, t_eval)
    pieces, counters, sol = run.integrate(edges, t_out, rtol, atol, max_step)
    return run.result(pieces, counters, sol)


Setup = tuple[Callable[[float, Array], Array], dict[str, object], "_Watch | None"]
"""A storage choice's right-hand side, its solver options (Jacobian) and its denominators'
watch (or None)."""


class _Run:
    """One ``simulate`` call: its values, shapes and storage choices, and the solves between
    breakpoints and switches of storage."""

    def __init__(self, model: Model, t_span: tuple[float, float],
                 x0: ArrayLike | Mapping[str, float] | None,
                 parameters: Mapping[str, ArrayLike] | None,
                 inputs: Mapping[str, InputValue] | None, method: str, energy: bool,
                 switch_storage: bool, jacobian: JacobianSource) -> None:  # fmt: skip
        self.model, self.method, self.energy, self.jacobian = model, method, energy, jacobian
        eq = self.eq = model.equations
        n = self.n = len(eq.states)
        self.t0, self.t_end = float(t_span[0]), float(t_span[1])
        p = self.p = _parameter_values(model, parameters or {})
        u = self.u = _input_signals(model, inputs or {}, self.t0)
        y0 = _initial_states(model, x0, p)
        input_shapes = [np.shape(s.at(self.t0)) for s in u]
        batch = self.batch = np.broadcast_shapes(y0.shape[1:], *map(np.shape, p), *input_shapes)
        if len(batch) > 1:
            raise ValueError(f"only one trailing batch axis is supported, got batch shape {batch}")
        if y0.ndim == 1:
            y0 = y0.reshape(n, *[1] * len(batch))
        y0 = np.broadcast_to(y0, (n, *batch)).astype(float)
        extra = (len(eq.source_power) + len(eq.dissipated_power)) if energy else 0
        self.m = n + extra
        if energy:
            y0 = np.concatenate([y0, np.zeros((extra, *batch))])
        self.shape = (self.m, *batch)
        if method == "LSODA" and batch:
            raise ValueError(
                "LSODA takes only dense Jacobians, too large for a batch: use BDF or Radau for a "
                "stiff batch, RK45 or DOP853 otherwise"
            )
        self.switcher = model.switcher() if switch_storage and not batch else None
        self.choices = self.switcher.models if self.switcher is not None else [model]
        self.setups: dict[int, Setup] = {}
        # the switcher's healths take floats (a batch, whose inputs may be arrays, has none)
        self.inputs_now = _inputs_at(u, scalar=self.switcher is not None)
        self.current = 0  # the storage choice being solved
        self.switches = 0  # switches of storage so far
        self.y0 = self._first_choice(y0)

    def _first_choice(self, y0: Array) -> Array:
        """The initial state in the storage choice it starts on (and that choice set up)."""
        n, p, t0, switcher = self.n, self.p, self.t0, self.switcher
        if switcher is not None and switcher.margin(0, t0, y0[:n].reshape(-1), p,
                                                    self.inputs_now(t0)) < 0:  # fmt: skip
            self.current, x_new = switcher.switch(0, t0, y0[:n].reshape(-1), p,
                                                  self.inputs_now(t0))  # fmt: skip
            y0 = np.concatenate([x_new, y0[n:].reshape(-1)]).reshape(self.shape)
        self.setup(self.current, y0[:n], t0)
        return y0

    def setup(self, k: int, x: Array, t: float) -> Setup:
        """Choice ``k``'s right-hand side, solver options and watch, made on first use."""
        if k not in self.setups:
            chosen, p, u, shape, n = self.choices[k], self.p, self.u, self.shape, self.n
            options: dict[str, object] = {}
            if self.method in IMPLICIT_METHODS:
                jac = None
                if self.jacobian == "analytic":
                    with contextlib.suppress(NoDerivativeError):  # a user function without one
                        jac = _jacobian(chosen, p, u, shape, n, self.energy)
                if jac is not None:
                    options["jac"] = jac
                elif self.batch:  # FD grouped by the block-diagonal structure of a batch
                    options["jac_sparsity"] = scipy.sparse.kron(
                        np.ones((self.m, self.m)), scipy.sparse.identity(self.batch[0]))
            watch = _watch_denominators(chosen, p, u, x, t, shape, n)
            self.setups[k] = (_right_hand_side(chosen, self.energy, p, u, shape, n), options,
                              watch)  # fmt: skip
        return self.setups[k]

    def switch_event(self, k: int) -> Callable[[float, Array], float]:
        """A terminal event where choice ``k`` stops being the healthiest storage."""

        def margin(t: float, y: Array) -> float:
            return self.switcher.margin(k, t, y[: self.n], self.p, self.inputs_now(t))  # type: ignore[union-attr]

        margin.terminal = True  # type: ignore[attr-defined]
        margin.direction = -1  # type: ignore[attr-defined]
        return margin

    def integrate(self, edges: list[float], t_out: Array | None, rtol: float, atol: float,
                  max_step: float) -> tuple[list[Piece], Array, object]:  # fmt: skip
        """Every segment between breakpoints solved in turn; the pieces (times, states in their
        choice, choice), the solvers' (nfev, njev, nlu) and the last solve."""
        pieces: list[Piece] = []
        counters = np.zeros(3, dtype=int)
        y_start = self.y0.reshape(-1)
        solver = {"method": self.method, "rtol": rtol, "atol": atol, "max_step": max_step}
        for a, b in itertools.pairwise(edges):
            last = b == self.t_end
            seg_eval = None
            if t_out is not None:  # a sample at a breakpoint belongs to the segment it starts
                inside = t_out[(t_out >= a) & ((t_out <= b) if last else (t_out < b))]
                seg_eval = inside if last else np.append(inside, b)  # b: where the next starts
            sol = self._segment(a, b, y_start, seg_eval, last, t_out is not None, solver,
                                pieces, counters)  # fmt: skip
            if not sol.success:
                break
            y_start = sol.y[:, -1]
        return pieces, counters, sol

    def _segment(self, a: float, b: float, y_start: Array, seg_eval: Array | None, last: bool,
                 sampled: bool, solver: dict[str, object], pieces: list[Piece],
                 counters: Array) -> object:  # fmt: skip
        """One segment [a, b], restarted at each switch of storage; its pieces appended."""
        start = a
        while True:
            fun, options, watch = self.setup(self.current, y_start.reshape(self.shape)[: self.n],
                                             start)  # fmt: skip
            others = [] if self.switcher is None else [self.switch_event(self.current)]
            piece_eval = None if seg_eval is None else seg_eval[seg_eval >= start]
            sol = _solve_watched(fun, (start, b), y_start, piece_eval, watch, others,
                                 {**solver, **options})  # fmt: skip
            counters += (sol.nfev, sol.njev, sol.nlu)
            fired = [len(te) > 0 for te in sol.t_events] if sol.status == 1 else []
            if watch is not None and fired and fired[0]:  # a denominator reached zero
                raise watch.error(float(sol.t_events[0][0]), sol.y_events[0][0])
            if not (fired and fired[-1]):
                keep = slice(None) if last or not sol.success else slice(0, -1)
                pieces.append((sol.t[keep], sol.y[:, keep], self.current))
                return sol
            # the other choice of storage is now the healthier
            self.switches += 1
            if self.switches > MAX_SWITCHES:
                raise SimulationFailedError(start, "the choice of storage keeps switching")
            t_switch, y_switch = float(sol.t_events[-1][0]), sol.y_events[-1][0]
            keep = slice(None) if sampled else slice(0, -1)
            pieces.append((sol.t[keep], sol.y[:, keep], self.current))
            self.current, x_new = self.switcher.switch(self.current, t_switch,  # type: ignore[union-attr]
                                                       y_switch[: self.n], self.p,
                                                       self.inputs_now(t_switch))  # fmt: skip
            y_start = np.concatenate([x_new, y_switch[self.n :]])
            start = t_switch
            if piece_eval is not None:
                seg_eval = seg_eval[seg_eval > t_switch]  # type: ignore[index]

    def result(self, pieces: list[Piece], counters: Array, sol: object) -> SimulationResult:
        """The pieces joined in the first choice's states, with the solve's outcome."""
        eq, n, p, u = self.eq, self.n, self.p, self.u
        t = np.concatenate([piece[0] for piece in pieces]) if len(pieces) > 1 else pieces[0][0]
        others: list[tuple[slice, Model, Array]] = []
        rows = []
        offset = 0
        for times, states, k in pieces:
            if k != 0:  # in the first choice's states, and kept as solved for outputs
                others.append((slice(offset, offset + times.size), self.choices[k], states))
                chosen = self.choices[k]
                mapped = chosen.cached("to_first", state_map(chosen.equations, eq))
                with np.errstate(all="ignore"):
                    values = mapped(times, states[:n], p, [s.on_grid(times) for s in u])
                states = np.concatenate([np.array([np.broadcast_to(v, times.shape)
                                                   for v in values]).reshape(n, times.size),
                                         states[n:]])  # fmt: skip
            rows.append(states)
            offset += times.size
        joined = rows[0] if len(rows) == 1 else np.concatenate(rows, axis=1)
        y = joined.reshape(*self.shape, t.size)
        names = [*eq.source_power, *eq.dissipated_power] if self.energy else []
        quadratures = {name: y[n + i] for i, name in enumerate(names)}
        return SimulationResult(
            t=t,
            y=y[:n],
            state_names=self.model.state_names,
            success=bool(sol.success),  # type: ignore[attr-defined]
            status=0 if sol.success else int(sol.status),  # type: ignore[attr-defined]
            message=str(sol.message),  # type: ignore[attr-defined]
            nfev=int(counters[0]),
            njev=int(counters[1]),
            nlu=int(counters[2]),
            model=self.model,
            parameters=tuple(p),
            inputs=tuple(u),
            energy_in={k: v for k, v in quadratures.items() if k in eq.source_power},
            dissipated={k: v for k, v in quadratures.items() if k in eq.dissipated_power},
            switched=others,
        )


Piece = tuple[Array, Array, int]
"""Times, states (in the storage choice they were solved in), that choice."""


def _edges_and_samples(t0: float, t_end: float, breakpoints: Sequence[float],
                       t_eval: ArrayLike | None) -> tuple[list[float], Array | None]:  # fmt: skip
    """The segments' edges (t0, the breakpoints inside, t_end) and the output times, checked."""
    cuts = sorted({float(b) for b in breakpoints if t0 < b < t_end})
    if cuts and t_eval is None:
        raise ValueError("t_eval is required when breakpoints are given")
    t_out = None if t_eval is None else np.asarray(t_eval, dtype=float)
    if t_out is not None and (np.any(t_out < t0) or np.any(t_out > t_end)):
        raise ValueError(f"t_eval must lie within t_span = ({t0}, {t_end})")
    return [t0, *cuts, t_end], t_out


def _inputs_at(u: Sequence[InputSignal], scalar: bool) -> Callable[[float], Sequence[object]]:
    """A function t -> input values; constants are built once, not on every call."""
    if not any(callable(s.value) for s in u):
        fixed = tuple(float(s.value) if scalar else s.value for s in u)  # type: ignore[arg-type]
        return lambda t: fixed
    if scalar:
        return lambda t: [float(s.at(t)) for s in u]  # type: ignore[arg-type]
    return lambda t: [s.at(t) for s in u]


def _right_hand_side(
    model: Model,
    energy: bool,
    p: list[object],
    u: list[InputSignal],
    shape: tuple[int, ...],
    n: int,
) -> Callable[[float, Array], Array]:
    """The function solve_ivp calls: floats for one scenario, arrays for a batch."""
    if len(shape) > 1:
        return _batched_right_hand_side(model, energy, p, u, shape, n)
    scalar = model.right_hand_side(energy, "scalar")
    c_scalar = scalar.prepare(p)
    scalar_inputs = _inputs_at(u, scalar=True)
    isfinite = math.isfinite
    native = model.native_right_hand_side(energy)
    if native is not None:
        machine = native.bind(c_scalar)

        def single_native(t: float, y: Array) -> Array:
            values, total = machine(t, y, scalar_inputs(t))
            if not isfinite(total):  # NaN or infinite somewhere (their sum)
                _raise_domain_error(model, t, y[:n], p, u, shape)
            return values

        return single_native
    evaluate = scalar.evaluate
    asarray = np.array
    vector_inputs = _inputs_at(u, scalar=False)

    @cache
    def vector() -> tuple[Compiled, tuple]:
        """The numpy flavour and its prepared constants, compiled on first use: only where
        the floats' arithmetic fails (most runs never need it)."""
        function = model.right_hand_side(energy, "numpy")
        return function, function.prepare(p)

    def single(t: float, y: Array) -> Array:
        try:
            values = evaluate(t, y[:n].tolist(), c_scalar, scalar_inputs(t))
        except (ArithmeticError, ValueError):  # x/0, overflow: numpy gives inf/NaN instead
            function, c_vector = vector()
            with np.errstate(all="ignore"):
                values = function.evaluate(t, y[:n], c_vector, vector_inputs(t))
        except ImplicitSolveError as error:
            raise error.at(t) from None
        if not isfinite(sum(values)):  # NaN or infinite somewhere (one check, no array)
            _raise_domain_error(model, t, y[:n], p, u, shape)
        return asarray(values, dtype=float)

    return single


def _batched_right_hand_side(
    model: Model,
    energy: bool,
    p: list[object],
    u: list[InputSignal],
    shape: tuple[int, ...],
    n: int,
) -> Callable[[float, Array], Array]:
    """The right-hand side of a batch: numpy arrays with the batch on a trailing axis."""
    vector = model.right_hand_side(energy, "numpy")
    c_vector = vector.prepare(p)
    vector_inputs = _inputs_at(u, scalar=False)

    def batched(t: float, y: Array) -> Array:
        x = y.reshape(shape)
        try:
            with np.errstate(all="ignore"):  # a non-finite value is diagnosed below
                values = vector.evaluate(t, x[:n], c_vector, vector_inputs(t))
        except ImplicitSolveError as error:
            raise error.at(t) from None
        out = np.empty(shape)
        for i, v in enumerate(values):
            out[i] = v
        if not np.isfinite(out).all():
            _raise_domain_error(model, t, x[:n], p, u, shape)
        return out.reshape(-1)

    return batched


def _raise_domain_error(model: Model, t: float, x: Array, p: list[object],
                        u: list[InputSignal], shape: tuple[int, ...]) -> None:  # fmt: skip
    """Raise the DomainError explaining non-finite derivatives (the first batch member with
    one, for a batch); return if no single operation is to blame."""
    member: tuple[int, ...] = ()
    if len(shape) > 1:
        with np.errstate(all="ignore"):
            values = model.rhs(t, x, p, [s.at(t) for s in u])
        rows = np.array([np.broadcast_to(v, shape[1:]) for v in values])
        member = (int(np.argmax(~np.all(np.isfinite(rows), axis=0))),)
    pick = (lambda v: np.asarray(v)[member] if np.ndim(v) else v) if member else (lambda v: v)
    error = domain_error(model, t, [pick(xi) for xi in x] if member else x,
                         [pick(pi) for pi in p], [pick(s.at(t)) for s in u])  # fmt: skip
    if error is not None:
        raise error


def _parameter_values(model: Model, overrides: Mapping[str, ArrayLike]) -> list[object]:
    unknown = sorted(set(overrides) - set(model.parameter_names))
    if unknown:
        raise KeyError(
            f"unknown parameter {unknown[0]!r}; parameters are: {', '.join(model.parameter_names)}"
        )
    values = []
    for name in model.parameter_names:
        value = overrides.get(name, model.equations.parameters[name])
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(
                f"parameter {name!r} = {value!r}: must be a real number or an array of shape (k,)"
            ) from None
        if array.ndim > 1 or not np.all(np.isfinite(array)):
            raise ValueError(
                f"parameter {name!r} = {value!r}: must be finite, a number or shape (k,)"
            )
        values.append(float(array) if array.ndim == 0 else array)
    return values


def _input_signals(model: Model, given: Mapping[str, InputValue], t0: float) -> list[InputSignal]:
    """Each input as given (or its source's default), checked now: callable at t0, returning
    finite reals of shape () or (k,); whether it also takes an array of times."""
    unknown = sorted(set(given) - set(model.input_names))
    if unknown:
        raise KeyError(f"unknown input {unknown[0]!r}; inputs are: {', '.join(model.input_names)}")
    signals = []
    rates = model.equations.input_rates
    for name in model.input_names:
        value = given.get(name, model.equations.inputs[name])
        if value is None and name in rates:
            value = input_derivative(rates[name], given.get(rates[name],
                                     model.equations.inputs[rates[name]]))  # fmt: skip
        if value is None:
            raise ValueError(f"input {name!r} has no default: pass inputs={{{name!r}: u(t)}}")
        signals.append(_checked_input(name, value, t0))
    return signals


def input_derivative(name: str, value: object) -> object:
    """The time derivative of an input value: 0 for a number or an array (constant in time),
    ``value.derivative()`` for an input that can give its own (the ``DifferentiableInput``
    protocol); a black-box function of time is refused."""
    if value is None:
        raise ValueError(f"input {name!r} has no default: pass inputs={{{name!r}: u(t)}}")
    if not callable(value):
        return np.zeros_like(np.asarray(value, dtype=float)) if np.ndim(value) else 0.0
    derivative = getattr(value, "derivative", None)
    if not callable(derivative):
        raise ValueError(
            f"input {name!r} is a black-box function of time, but the equations need its "
            "derivative (a source imposing the motion of dependent storage): give an object "
            "with a derivative() method returning du/dt (e.g. a profile), or inputs="
            f"{{{input_rate_name(name)!r}: du/dt}}"
        )
    try:
        return derivative()
    except Exception as exc:
        raise ValueError(f"input {name!r}: its derivative() raised {exc}") from exc


def _checked_input(name: str, value: object, t0: float) -> InputSignal:
    allowed = "a finite real number, an array of shape (k,), or a function u(t) returning one"
    sample = value
    if callable(value):
        try:
            sample = value(t0)
        except Exception as exc:
            raise ValueError(
                f"input {name!r}: u({t0:g}) raised {exc!r}; expected {allowed}"
            ) from exc
    try:
        array = np.asarray(sample, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"input {name!r} gave {sample!r}; expected {allowed}") from None
    if array.ndim > 1 or not np.all(np.isfinite(array)):
        raise ValueError(f"input {name!r} gave {sample!r} at t = {t0:g}; expected {allowed}")
    if not callable(value):
        return InputSignal(name, float(array) if array.ndim == 0 else array)
    grid = np.array([t0, t0])
    try:
        on_grid = np.asarray(value(grid), dtype=float)
        vectorised = on_grid.shape == (*array.shape, 2) or on_grid.shape == (2,)
    except Exception:  # a function of one float only: evaluated point by point on grids
        vectorised = False
    return InputSignal(name, value, vectorised)


def _initial_states(
    model: Model, x0: ArrayLike | Mapping[str, float] | None, p: list[object]
) -> Array:
    """Initial states: x0 where given, else the states' defaults (expressions of parameters
    evaluated with this solve's values)."""
    initial = [s.initial for s in model.equations.states]
    expressions = [v for v in initial if isinstance(v, Expr)]
    if expressions:
        zeros = [0.0] * len(initial)  # the expressions depend on parameters only
        values = iter(model.cached("initial", expressions)(0.0, zeros, p, [0.0] * len(
            model.input_names)))  # fmt: skip
        initial = [next(values) if isinstance(v, Expr) else v for v in initial]
    defaults = np.array(np.broadcast_arrays(*initial), dtype=float) if initial else np.zeros(0)
    if x0 is None:
        return defaults
    if isinstance(x0, Mapping):
        unknown = sorted(set(x0) - set(model.state_names))
        if unknown:
            raise KeyError(f"unknown state {unknown[0]!r}; states are: {model.state_names}")
        values = [np.asarray(x0.get(s, d), dtype=float) for s, d in zip(
            model.state_names, defaults, strict=True)]  # fmt: skip
        return np.array(np.broadcast_arrays(*values))
    array = np.asarray(x0, dtype=float)
    if array.shape[:1] != (len(defaults),):
        raise ValueError(f"x0 must have {len(defaults)} rows (one per state), got {array.shape}")
    return array


def _jacobian(
    model: Model,
    p: list[object],
    u: list[InputSignal],
    shape: tuple[int, ...],
    n: int,
    energy: bool,
) -> Callable[[float, Array], object]:
    """The analytic Jacobian of the (possibly batched, energy-augmented) right-hand side."""
    m = shape[0]
    batch = int(np.prod(shape[1:], dtype=int))
    if len(shape) == 1:
        entries, scalar = model.jacobian_entries(energy, "scalar")
        rows = np.array([i for i, _ in entries], dtype=int)
        cols = np.array([j for _, j in entries], dtype=int)
        c_scalar = scalar.prepare(p)
        scalar_inputs, vector_inputs = _inputs_at(u, scalar=True), _inputs_at(u, scalar=False)

        @cache
        def vector() -> tuple[Compiled, object]:
            """The numpy flavour and its prepared constants, compiled on first use: only where
            the floats' arithmetic fails (most runs never need it)."""
            _, function = model.jacobian_entries(energy, "numpy")
            return function, function.prepare(p)

        def dense(t: float, y: Array) -> Array:
            jac = np.zeros((m, m))
            try:
                jac[rows, cols] = scalar.evaluate(t, y[:n].tolist(), c_scalar, scalar_inputs(t))
            except (ArithmeticError, ValueError):
                function, c_vector = vector()
                with np.errstate(all="ignore"):
                    values = function.evaluate(t, y[:n], c_vector, vector_inputs(t))
                jac[rows, cols] = [np.broadcast_to(v, ()) for v in values]
            return jac

        return dense
    entries, function = model.jacobian_entries(energy, "numpy")
    rows = np.array([i for i, _ in entries], dtype=int)
    cols = np.array([j for _, j in entries], dtype=int)
    c = function.prepare(p)
    inputs_at = _inputs_at(u, scalar=False)
    # Flattened index of (state i, batch b) is i * batch + b: block structure per batch member.
    offsets = np.arange(batch)
    sparse_rows = (rows[:, None] * batch + offsets).ravel()
    sparse_cols = (cols[:, None] * batch + offsets).ravel()
    size = m * batch

    def sparse(t: float, y: Array) -> scipy.sparse.csc_matrix:
        x = y.reshape(m, batch)[:n]
        values = function.evaluate(t, x, c, inputs_at(t))
        data = np.concatenate([np.broadcast_to(np.asarray(v, float), (batch,)) for v in values])
        return scipy.sparse.csc_matrix((data, (sparse_rows, sparse_cols)), shape=(size, size))

    return sparse


def _solve_watched(fun: Callable[[float, Array], Array], span: tuple[float, float],
                   y_start: Array, t_eval: Array | None, watch: _Watch | None,
                   others: list[Callable[[float, Array], float]],
                   options: dict[str, object]) -> object:  # fmt: skip
    """``solve_ivp`` on one piece, with the watch on the denominators (``_Watch``) first among
    its events (then ``others``).

    solve_ivp looks at an event only at the end of each step. An unbatched run on one of
    scipy's solvers therefore only records the steps' ends (``_recording``) and evaluates the
    denominators there ``RECORDED_STEPS`` at a time; where one of them comes near the floor
    (which ends the solve), or the solve fails or raises, the piece is solved again with the
    watch as the terminal event on each step, which stops it where it stopped before. Speed
    only: on a free robot's budget stages the watch on each step took a third of the solves'
    time.
    """
    method = options["method"]
    if watch is not None and watch.scalar is not None and method in SOLVERS:
        watch.start_recording()
        watch.record(span[0], y_start)
        recording = {**options, "method": _recording(SOLVERS[method], watch)}  # type: ignore[index]
        with contextlib.suppress(Exception):  # solved again below, as it fails there
            sol = solve_ivp(fun, span, y_start, t_eval=t_eval,
                            events=[_in_the_watchs_place, *others] if others else None,
                            **recording)  # fmt: skip
            if sol.success and watch.clear_of_floor():
                return sol
    events = ([] if watch is None else [watch.event]) + others
    return solve_ivp(fun, span, y_start, t_eval=t_eval, events=events or None, **options)


def _in_the_watchs_place(t: float, y: Array) -> float:
    """An event that never fires, first where the watch's event would be (``_segment`` reads
    the events by their place)."""
    return 1.0


SOLVERS: dict[str, type[OdeSolver]] = {solver.__name__: solver
                                       for solver in (RK45, RK23, DOP853, Radau, BDF, LSODA)}
"""scipy's solvers by the names ``solve_ivp`` takes."""


def _recording(solver: type[OdeSolver], watch: _Watch) -> type[OdeSolver]:
    """``solver`` with each step's end handed to ``watch.record`` (its ``_step_impl``, the
    step scipy's solvers implement), and the step failed once one was not clear of the floor."""

    class Recording(solver):  # type: ignore[valid-type, misc]
        def _step_impl(self) -> tuple[bool, str | None]:
            success, message = super()._step_impl()
            if success and not watch.record(self.t, self.y):
                return False, "a watched denominator came near zero"
            return success, message

    return Recording


@dataclass
class _Watch:
    """The state-dependent denominators of the equations, as one solve_ivp event: the smallest
    of d_i(x) / d_i(x0) falls through ``SINGULAR_FLOOR`` when any of them nears zero. An
    unbatched run evaluates them on floats (``scalar``, which gives its flavour's compiled
    function and constants), as its right-hand side does, and on arrays only where the floats
    fail; or its solver records the steps' ends (``record``), checked in batches
    (``clear_of_floor``)."""

    watched: list[Denominator]
    compiled: Compiled
    prepared: tuple
    inputs: Callable[[float], Sequence[object]]
    grid: Callable[[Array], Sequence[object]]  # the inputs on an array of times
    scale: Array
    shape: tuple[int, ...]
    n: int
    scalar: Callable[[], tuple[Compiled, tuple, Callable[[float], Sequence[object]]]] | None = None
    times: list[float] = field(default_factory=list)  # steps' ends recorded (``record``)
    states: list[Array] = field(default_factory=list)
    clear: bool = True  # whether every step's end checked so far was clear of the floor

    def values(self, t: float, y: Array) -> Array:
        x = y.reshape(self.shape)[: self.n]
        with np.errstate(all="ignore"):
            raw = self.compiled.evaluate(t, x, self.prepared, self.inputs(t))
        return np.array([np.broadcast_to(v, self.shape[1:]) for v in raw], dtype=float)

    def event(self, t: float, y: Array) -> float:
        return float(np.min(np.nan_to_num(self._floats(t, y) / self.scale, nan=-1.0))
                     ) - SINGULAR_FLOOR  # fmt: skip

    def _floats(self, t: float, y: Array) -> Array:
        """``values``, on floats where the run is unbatched and the floats' arithmetic holds."""
        if self.scalar is not None:
            compiled, prepared, inputs = self.scalar()
            with contextlib.suppress(ArithmeticError, ValueError):  # x/0, overflow: arrays
                return np.array(compiled.evaluate(t, y[: self.n].tolist(), prepared, inputs(t)))
        return self.values(t, y)

    event.terminal = True  # type: ignore[attr-defined]
    event.direction = -1  # type: ignore[attr-defined]

    def start_recording(self) -> None:
        """Forget what ``record`` kept: a new piece starts."""
        self.times.clear()
        self.states.clear()
        self.clear = True

    def record(self, t: float, y: Array) -> bool:
        """Keep a step's end for ``clear_of_floor``, which checks every ``RECORDED_STEPS`` of
        them as they come; whether all checked so far were clear of the floor."""
        if self.clear:
            self.times.append(t)
            self.states.append(y[: self.n].copy())
            if len(self.times) >= RECORDED_STEPS:
                self.clear_of_floor()
        return self.clear

    def clear_of_floor(self) -> bool:
        """Whether every step's end recorded so far keeps each denominator above twice the
        floor (on arrays, whose round-off may differ from the floats' event: the margin leaves
        a near miss to the event); the steps checked are forgotten."""
        if self.clear and self.times:
            times = np.array(self.times)
            with np.errstate(all="ignore"):
                raw = self.compiled.evaluate(times, np.array(self.states).T, self.prepared,
                                             self.grid(times))  # fmt: skip
            values = np.array([np.broadcast_to(v, times.shape) for v in raw], dtype=float)
            ratio = np.nan_to_num(values / self.scale[:, None], nan=-1.0)
            self.clear = bool(np.all(ratio > 2.0 * SINGULAR_FLOOR))
        self.times.clear()
        self.states.clear()
        return self.clear

    def error(self, t: float, y: Array) -> SingularReductionError:
        ratio = (self.values(t, y) / self.scale).reshape(len(self.scale), -1).min(axis=1)
        worst = self.watched[int(np.argmin(ratio))]
        return SingularReductionError(t, worst.expr, worst.elements, worst.why)


def _watch_denominators(
    model: Model,
    p: list[object],
    u: list[InputSignal],
    x0: Array,
    t0: float,
    shape: tuple[int, ...],
    n: int,
) -> _Watch | None:
    """Check the denominators at the start (raise if one is zero) and watch those that change
    along the run; None if there is nothing to watch."""
    denominators = model.equations.denominators
    if not denominators:
        return None
    compiled = model.cached("denominators", [d.expr for d in denominators])
    prepared = compiled.prepare(p)
    inputs = _inputs_at(u, scalar=False)
    with np.errstate(all="ignore"):
        raw = compiled.evaluate(t0, x0, prepared, inputs(t0))
    start = np.array([np.broadcast_to(v, shape[1:]) for v in raw], dtype=float)
    for d, value in zip(denominators, start, strict=True):
        if not np.all(np.abs(value) > 0):
            raise SingularReductionError(t0, d.expr, d.elements, d.why)
    watched = [i for i, d in enumerate(denominators) if d.varies]
    if not watched:
        return None
    exprs = [denominators[i].expr for i in watched]
    compiled = model.cached("denominators", exprs)  # the same, where every one varies
    scalar = None
    if len(shape) == 1:

        @cache
        def scalar() -> tuple[Compiled, tuple, Callable[[float], Sequence[object]]]:
            """The floats' flavour, compiled on first use: only the solve on each step's event
            calls it (most solves only record their steps, ``_solve_watched``)."""
            floats = model.cached("denominators", exprs, "scalar")
            return floats, floats.prepare(p), _inputs_at(u, scalar=True)

    return _Watch([denominators[i] for i in watched], compiled, compiled.prepare(p), inputs,
                  lambda times: [s.on_grid(times) for s in u], start[watched], shape, n,
                  scalar)  # fmt: skip


__all__ = [
    "BondValues",
    "DifferentiableInput",
    "InputSignal",
    "Model",
    "SimulationResult",
    "compile_model",
    "input_derivative",
    "simulate",
]
