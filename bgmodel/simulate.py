"""Numerical simulation of derived state equations with ``scipy.integrate.solve_ivp``.

``compile_model`` turns ``StateEquations`` into a ``Model`` with fast right-hand sides (and an
analytic Jacobian for stiff solvers); ``simulate`` integrates it and returns a
``SimulationResult``. A batch of scenarios is one solve: give any parameter or input as an array
of shape (k,) (or initial states of shape (n, k)); states then carry a trailing batch axis.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from bgmodel.codegen import CompiledFunction, compile_function
from bgmodel.equations import StateEquations
from bgmodel.errors import SimulationFailedError
from bgmodel.expr import ZERO, Expr, diff

Array = NDArray[np.float64]
InputValue = float | ArrayLike | Callable[[float], float | Array]
IMPLICIT_METHODS = ("Radau", "BDF", "LSODA")


@dataclass
class Model:
    """Compiled state equations: the right-hand side and friends, ready for solvers.

    Attributes:
        equations: what was compiled.
        state_names, parameter_names, input_names: the argument order of compiled functions.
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
        self.rhs = self.function("rhs", eq.derivatives)
        self._jacobians: dict[bool, tuple[list[tuple[int, int]], CompiledFunction]] = {}

    def function(self, name: str, outputs: Sequence[Expr]) -> CompiledFunction:
        """Compile ``outputs`` as ``f(t, x, p, u) -> tuple`` with this model's argument order."""
        return compile_function(
            name, outputs, self.state_names, self.parameter_names, self.input_names
        )

    @cached_property
    def rhs_with_energy(self) -> CompiledFunction:
        """dx/dt followed by each source's and each resistor's power (energy quadratures)."""
        eq = self.equations
        powers = [*eq.source_power.values(), *eq.dissipated_power.values()]
        return self.function("rhs_energy", [*eq.derivatives, *powers])

    def jacobian_entries(
        self, energy: bool = False
    ) -> tuple[list[tuple[int, int]], CompiledFunction]:
        """Structurally non-zero entries (i, j) of d(dx_i/dt)/dx_j and a function computing them.

        With ``energy``, the rows of the energy quadratures (source and resistor powers) follow
        the state rows; no expression depends on a quadrature, so their columns are zero.
        """
        key = bool(energy)
        if key not in self._jacobians:
            eq = self.equations
            rows = list(eq.derivatives)
            if energy:
                rows += [*eq.source_power.values(), *eq.dissipated_power.values()]
            symbols = [s.symbol for s in eq.states]
            entries: list[tuple[int, int]] = []
            values: list[Expr] = []
            for i, d in enumerate(rows):
                for j, x in enumerate(symbols):
                    dij = diff(d, x)
                    if dij is not ZERO:
                        entries.append((i, j))
                        values.append(dij)
            self._jacobians[key] = (entries, self.function("jacobian", values))
        return self._jacobians[key]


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
    inputs: tuple[InputValue, ...]
    energy_in: dict[str, Array] = field(default_factory=dict)
    dissipated: dict[str, Array] = field(default_factory=dict)

    def raise_for_status(self) -> SimulationResult:
        """Raise SimulationFailedError (time reached, reason) if the solve failed or went
        non-finite."""
        if not self.success or not np.all(np.isfinite(self.y)):
            reached = float(self.t[-1]) if self.t.size else float("nan")
            raise SimulationFailedError(reached, self.message or "non-finite state")
        return self

    def state(self, name: str) -> Array:
        """One state's history by name."""
        return self.y[self.state_names.index(name)]

    def evaluate(self, exprs: Sequence[Expr]) -> list[Array]:
        """Values of expressions (in states, parameters, inputs, t) at every output time."""
        function = self.model.function("evaluate", exprs)
        batched = self.y.ndim == 3
        if not batched:
            u = [_input_at(v, self.t) for v in self.inputs]
            values = function(self.t, self.y, self.parameters, u)
            return [np.broadcast_to(np.asarray(v, float), self.t.shape).copy() for v in values]
        shape = self.y.shape[1:]
        out = [np.empty(shape) for _ in exprs]
        for j, t in enumerate(self.t):
            u = [_input_at(v, t) for v in self.inputs]
            for o, v in zip(out, function(t, self.y[:, :, j], self.parameters, u), strict=True):
                o[:, j] = v
        return out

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


def _input_at(value: InputValue, t: float | Array) -> float | Array:
    return value(t) if callable(value) else value  # type: ignore[return-value]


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
) -> SimulationResult:
    """Integrate a model over ``t_span``.

    Args:
        model: compiled model (or equations, compiled here).
        t_span: (t0, t_end), s.
        x0: initial states: an array of shape (n,) or (n, k), or a mapping name -> value;
            missing states take the graph's initial values.
        parameters: overrides of parameter values (floats, or arrays of shape (k,) for a batch).
        inputs: input signals by name: functions u(t) (vectorised in t, returning float or
            shape (k,)) or constants; sources' defaults apply where not given.
        t_eval: output times (default: the solver's own steps; with breakpoints, required).
        method, rtol, atol, max_step: passed to ``solve_ivp``; implicit methods get the
            analytic Jacobian (sparse, block-diagonal for a batch), or finite differences when a
            user function has no derivative.
        breakpoints: times where inputs jump; the solver restarts there.
        energy: also integrate each source's delivered and each resistor's dissipated energy.
    """
    if isinstance(model, StateEquations):
        model = compile_model(model)
    eq = model.equations
    n = len(eq.states)
    p = _parameter_values(model, parameters or {})
    u = _input_values(model, inputs or {})
    y0 = _initial_states(model, x0)
    t0, t_end = float(t_span[0]), float(t_span[1])
    input_shapes = [np.shape(_input_at(v, t0)) for v in u]
    batch = np.broadcast_shapes(y0.shape[1:], *map(np.shape, p), *input_shapes)
    if len(batch) > 1:
        raise ValueError(f"only one trailing batch axis is supported, got batch shape {batch}")
    if y0.ndim == 1:
        y0 = y0.reshape(n, *[1] * len(batch))
    y0 = np.broadcast_to(y0, (n, *batch)).astype(float)
    function = model.rhs_with_energy if energy else model.rhs
    extra = (len(eq.source_power) + len(eq.dissipated_power)) if energy else 0
    m = n + extra
    if energy:
        y0 = np.concatenate([y0, np.zeros((extra, *batch))])
    shape = (m, *batch)

    def fun(t: float, y: Array) -> Array:
        x = y.reshape(shape)
        values = function(t, x[:n], p, [_input_at(v, t) for v in u])
        if not batch:
            return np.array(values, dtype=float)
        out = np.empty(shape)
        for i, v in enumerate(values):
            out[i] = v
        return out.reshape(-1)

    options: dict[str, object] = {}
    if method in IMPLICIT_METHODS:
        if method == "LSODA" and batch:
            raise ValueError(
                "LSODA takes only dense Jacobians, too large for a batch: use BDF or Radau for a "
                "stiff batch, RK45 or DOP853 otherwise"
            )
        try:
            options["jac"] = _jacobian(model, p, u, shape, n, energy)
        except ValueError:  # a user function without a derivative: finite differences then
            if batch:  # ... grouped by the block-diagonal structure of a batch
                block = scipy.sparse.kron(np.ones((m, m)), scipy.sparse.identity(batch[0]))
                options["jac_sparsity"] = block
    cuts = sorted({float(b) for b in breakpoints if t0 < b < t_end})
    if cuts and t_eval is None:
        raise ValueError("t_eval is required when breakpoints are given")
    t_out = None if t_eval is None else np.asarray(t_eval, dtype=float)
    if t_out is not None and (np.any(t_out < t0) or np.any(t_out > t_end)):
        raise ValueError(f"t_eval must lie within t_span = ({t0}, {t_end})")
    edges = [t0, *cuts, t_end]
    ts: list[Array] = []
    ys: list[Array] = []
    counters = np.zeros(3, dtype=int)
    y_start = y0.reshape(-1)
    for a, b in itertools.pairwise(edges):
        last = b == t_end
        seg_eval = None
        if t_out is not None:  # a sample at a breakpoint belongs to the segment it starts
            inside = t_out[(t_out >= a) & ((t_out <= b) if last else (t_out < b))]
            seg_eval = inside if last else np.append(inside, b)  # b: where the next starts
        sol = solve_ivp(fun, (a, b), y_start, method=method, t_eval=seg_eval, rtol=rtol,
                        atol=atol, max_step=max_step, **options)  # fmt: skip
        counters += (sol.nfev, sol.njev, sol.nlu)
        keep = slice(None) if last or not sol.success else slice(0, -1)
        ts.append(sol.t[keep])
        ys.append(sol.y[:, keep])
        if not sol.success:
            break
        y_start = sol.y[:, -1]
    t = ts[0] if len(ts) == 1 else np.concatenate(ts)
    y = (ys[0] if len(ys) == 1 else np.concatenate(ys, axis=1)).reshape(*shape, t.size)
    names = [*eq.source_power, *eq.dissipated_power] if energy else []
    quadratures = {name: y[n + i] for i, name in enumerate(names)}
    return SimulationResult(
        t=t,
        y=y[:n],
        state_names=model.state_names,
        success=bool(sol.success),
        status=int(sol.status),
        message=str(sol.message),
        nfev=int(counters[0]),
        njev=int(counters[1]),
        nlu=int(counters[2]),
        model=model,
        parameters=tuple(p),
        inputs=tuple(u),
        energy_in={k: v for k, v in quadratures.items() if k in eq.source_power},
        dissipated={k: v for k, v in quadratures.items() if k in eq.dissipated_power},
    )


def _parameter_values(model: Model, overrides: Mapping[str, ArrayLike]) -> list[object]:
    unknown = sorted(set(overrides) - set(model.parameter_names))
    if unknown:
        raise KeyError(
            f"unknown parameter {unknown[0]!r}; parameters are: {', '.join(model.parameter_names)}"
        )
    values = []
    for name in model.parameter_names:
        value = overrides.get(name, model.equations.parameters[name])
        values.append(float(value) if np.ndim(value) == 0 else np.asarray(value, dtype=float))
    return values


def _input_values(model: Model, given: Mapping[str, InputValue]) -> list[InputValue]:
    unknown = sorted(set(given) - set(model.input_names))
    if unknown:
        raise KeyError(f"unknown input {unknown[0]!r}; inputs are: {', '.join(model.input_names)}")
    values = []
    for name in model.input_names:
        value = given.get(name, model.equations.inputs[name])
        if value is None:
            raise ValueError(f"input {name!r} has no default: pass inputs={{{name!r}: u(t)}}")
        if callable(value):
            values.append(value)
        else:
            values.append(float(value) if np.ndim(value) == 0 else np.asarray(value, dtype=float))
    return values


def _initial_states(model: Model, x0: ArrayLike | Mapping[str, float] | None) -> Array:
    defaults = np.array([s.initial for s in model.equations.states], dtype=float)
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
    u: list[InputValue],
    shape: tuple[int, ...],
    n: int,
    energy: bool,
) -> Callable[[float, Array], object]:
    """The analytic Jacobian of the (possibly batched, energy-augmented) right-hand side."""
    entries, function = model.jacobian_entries(energy)
    m = shape[0]
    batch = int(np.prod(shape[1:], dtype=int))
    rows = np.array([i for i, _ in entries], dtype=int)
    cols = np.array([j for _, j in entries], dtype=int)
    if batch == 1 and len(shape) == 1:

        def dense(t: float, y: Array) -> Array:
            jac = np.zeros((m, m))
            values = function(t, y[:n], p, [_input_at(v, t) for v in u])
            jac[rows, cols] = np.array([np.broadcast_to(v, ()) for v in values], dtype=float)
            return jac

        return dense
    # Flattened index of (state i, batch b) is i * batch + b: block structure per batch member.
    offsets = np.arange(batch)
    sparse_rows = (rows[:, None] * batch + offsets).ravel()
    sparse_cols = (cols[:, None] * batch + offsets).ravel()
    size = m * batch

    def sparse(t: float, y: Array) -> scipy.sparse.csc_matrix:
        x = y.reshape(m, batch)[:n]
        values = function(t, x, p, [_input_at(v, t) for v in u])
        data = np.concatenate([np.broadcast_to(np.asarray(v, float), (batch,)) for v in values])
        return scipy.sparse.csc_matrix((data, (sparse_rows, sparse_cols)), shape=(size, size))

    return sparse
