"""Implicit equations solved inside the right-hand side: Newton on a small system F(z; a) = 0.

A nonlinear algebraic loop (a diode in series with a resistor), a derivative-causality
elimination whose accelerations enter nonlinearly, or a multiport law written implicitly (a
contact force that depends on the acceleration it causes) all come to the same thing: n
unknowns z defined by n residual expressions F_i(z, a) = 0, where a are the other symbols
(states, parameters, inputs, time). ``implicit_solution`` turns such a system into n
expression functions z_i = Z_i(a), so that everything downstream (code generation, batches,
output grids, analytic Jacobians, further differentiation) treats them as ordinary functions:

- **value**: Newton's method on F with the Jacobian dF/dz differentiated symbolically from the
  residuals and compiled with them, warm-started from the previous solution (successive
  right-hand side calls ask for nearby roots), with a backtracking line search on the scaled
  residual (a step that makes F non-finite, e.g. exp overflowing, or larger is halved), and one
  cold restart from the guess. Converged when every |F_i| is within 64 machine epsilons of the
  sum of the magnitudes of its terms, through products and piecewise laws (the rounding level
  of F_i itself; no absolute scale is assumed, so currents of pA and forces of kN converge
  alike), or the step is at the rounding level of z. Otherwise ``ImplicitSolveError`` names
  the system (and, from ``simulate``, the time).
- **derivatives** (implicit function theorem): dz/da = -(dF/dz)^-1 dF/da at the root, as
  expressions of the Z_i themselves, so Jacobians of the state equations stay analytic.

The numpy implementation iterates on whole arrays (a batch of scenarios, a grid of output
times) with a per-element line search; the scalar one on Python floats, as the unbatched
right-hand side calls it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from bgmodel.codegen import compile_function
from bgmodel.errors import ImplicitSolveError
from bgmodel.expr import (
    Add,
    Const,
    Expr,
    Function,
    Mul,
    Piecewise,
    Sym,
    absolute,
    add,
    apply,
    children,
    diff,
    gauss_jordan,
    mul,
    piecewise,
    postorder,
    substitute,
    symbol,
    to_text,
)

MAX_ITERATIONS = 2000
MAX_HALVINGS = 40
RESIDUAL_TOLERANCE = 64 * np.finfo(float).eps
"""|F_i| below this fraction of the sum of its terms' magnitudes is rounding: converged."""
STALL_STEP = 1e-8
"""A line search that cannot decrease the residual along a Newton step this small against |z|
is at the rounding floor of the residual: the step is taken and the solve has converged
(near a simple root the step is the error, which the step then squares away)."""
STEP_TOLERANCE = 64 * np.finfo(float).eps
"""A Newton step below this fraction of |z| is rounding (a residual amplified by its own
evaluation, e.g. exp of a difference, can stay above RESIDUAL_TOLERANCE): converged."""


def implicit_solution(
    name: str,
    residuals: Sequence[Expr],
    unknowns: Sequence[Sym],
    *,
    guess: Sequence[float] | None = None,
    description: str = "",
) -> list[Expr]:
    """Expressions for ``unknowns`` z solving ``residuals`` F(z, a) = 0.

    Args:
        name: an identifier for the generated functions (``<name>_z0``, ...).
        residuals: n expressions F_i, of the unknowns and any other symbols a.
        unknowns: n symbols (any kind; ``unknown`` by convention) the residuals are solved for.
        guess: the first Newton start (default zeros), also the cold restart.
        description: what the system is, for error messages (e.g. "the algebraic loop through
            bonds b1, b2").

    Returns:
        n expressions ``Z_i(a)`` (functions of the other symbols), in the order of ``unknowns``.
    """
    n = len(unknowns)
    if n == 0 or len(residuals) != n:
        raise ValueError(f"{name}: need as many residuals as unknowns (>= 1), got "
                         f"{len(residuals)} and {n}")  # fmt: skip
    if not name.isidentifier():
        raise ValueError(f"implicit system name {name!r} must be an identifier")
    jacobian = [diff(r, z) for r in residuals for z in unknowns]
    magnitudes = [_magnitude(r) for r in residuals]
    outputs = [*residuals, *magnitudes, *jacobian]
    parts = _unknown_free_parts(outputs, unknowns)
    args = [symbol(f"{name}.a{k}", "unknown") for k in range(len(parts))]
    lifted = substitute(outputs, dict(zip(parts, args, strict=True)))
    solver = _newton_solver(name, description or f"the implicit system {name}", lifted,
                            unknowns, args, guess)  # fmt: skip
    solver.arg_names = [to_text(part) for part in parts]
    functions: list[Function] = []
    partials = _Partials(lifted[:n], unknowns, args, functions)
    for i in range(n):
        functions.append(Function(
            f"{name}_z{i}",
            solver.numpy_output(i),
            (lambda *actual, i=i: partials.of(i, tuple(actual))),
            rf"\mathrm{{{name}}}_{{{i}}}",
            solver.scalar_output(i),
            arity=max(len(args), 1),
        ))  # fmt: skip
    if not args:  # nothing varies: a constant, folded at once
        return [apply(f, 0.0) for f in functions]
    return [apply(f, *parts) for f in functions]


def _unknown_free_parts(exprs: Sequence[Expr], unknowns: Sequence[Sym]) -> list[Expr]:
    """The largest parts of ``exprs`` free of ``unknowns`` (constants aside), each once, in a
    fixed order: the solve's arguments. A coefficient of the states and parameters alone (a
    contact's impedance, a magnitude's |m g|) is then computed once per solve, by the code
    that calls it, not at every Newton iteration and line-search trial."""
    targets = {id(u) for u in unknowns}
    free: dict[int, bool] = {}
    order = postorder(exprs)
    for node in order:
        free[id(node)] = id(node) not in targets and all(free[id(c)] for c in children(node))
    parts: dict[int, Expr] = {}
    for node in order:
        if free[id(node)]:
            continue
        for child in children(node):
            if free[id(child)] and not isinstance(child, Const):
                parts.setdefault(id(child), child)
    for root in exprs:  # an output free of the unknowns is a part whole
        if free[id(root)] and not isinstance(root, Const):
            parts.setdefault(id(root), root)
    return list(parts.values())


def _newton_solver(name: str, description: str, outputs: Sequence[Expr],
                   unknowns: Sequence[Sym], args: list[Sym],
                   guess: Sequence[float] | None) -> _Newton:  # fmt: skip
    """The residuals, their magnitudes and dF/dz (``outputs``, in that order) compiled on
    positional variables (z..., a...): on arrays in one function, on floats dF/dz apart (a
    converged point needs none)."""
    n = len(unknowns)
    plain = [symbol(f"_v{i}", "state") for i in range(n + len(args))]
    renamed = substitute(list(outputs), dict(zip((*unknowns, *args), plain, strict=True)))
    names = [s.name for s in plain]
    values = compile_function(f"newton_{name}", renamed[: 2 * n], names, [], [], "scalar")
    slopes = compile_function(f"newton_{name}_dz", renamed[2 * n :], names, [], [], "scalar")
    vector = compile_function(f"newton_{name}", renamed, names, [], [], "numpy")
    return _Newton(name, description, n, [a.name for a in args], (values.evaluate,
                   slopes.evaluate), vector.evaluate,
                   [0.0] * n if guess is None else [float(g) for g in guess])  # fmt: skip


class _Partials:
    """dz/da = -(dF/dz)^-1 dF/da at the root, as expressions of the solution functions."""

    def __init__(self, residuals: Sequence[Expr], unknowns: Sequence[Sym], args: list[Sym],
                 functions: list[Function]) -> None:  # fmt: skip
        self.residuals, self.unknowns, self.args = residuals, unknowns, args
        self.functions = functions  # filled by the caller
        self.memo: dict[tuple[Expr, ...], list[list[Expr]]] = {}

    def of(self, i: int, actual: tuple[Expr, ...]) -> tuple[Expr, ...]:
        if actual not in self.memo:
            n, m = len(self.unknowns), len(self.args)
            roots = [apply(f, *actual) for f in self.functions]
            at_root = dict(zip((*self.unknowns, *self.args), (*roots, *actual), strict=True))
            dz = [diff(r, z) for r in self.residuals for z in self.unknowns]
            da = [diff(r, a) for r in self.residuals for a in self.args]
            values = substitute([*dz, *da], at_root)
            fz, fa = values[: n * n], values[n * n :]
            columns = []
            for j in range(m):  # solve dF/dz s = -dF/da_j
                matrix = [[fz[r * n + c] for c in range(n)] for r in range(n)]
                columns.append(_solve_symbolic(matrix, [-fa[r * m + j] for r in range(n)]))
            self.memo[actual] = columns
        return tuple(column[i] for column in self.memo[actual])


def _magnitude(residual: Expr) -> Expr:
    """The scale of a residual's rounding: the magnitudes of its terms summed, through the
    factors of products and the pieces of piecewise laws (terms that cancel inside a factor,
    (a - b) / m, round at the scale of a and b, not of their difference)."""
    memo: dict[Expr, Expr] = {}

    def scale(e: Expr) -> Expr:
        if e not in memo:
            if isinstance(e, Add):
                memo[e] = add(*(scale(t) for t in e.terms))
            elif isinstance(e, Mul):
                memo[e] = mul(*(scale(f) for f in e.factors))
            elif isinstance(e, Piecewise):
                memo[e] = piecewise(*((scale(v), c) for v, c in zip(e.values, e.conditions,
                                      strict=True)), otherwise=scale(e.otherwise))  # fmt: skip
            else:
                memo[e] = absolute(e)
        return memo[e]

    return scale(residual)


def _solve_symbolic(matrix: list[list[Expr]], rhs: list[Expr]) -> list[Expr]:
    """matrix s = rhs by the engine's own symbolic elimination."""
    if len(rhs) == 1:
        return [rhs[0] / matrix[0][0]]
    return gauss_jordan(matrix, rhs)


def _newton_step(jac: list[float], r: list[float], n: int) -> list[float]:
    """-J^-1 r on floats (J row by row in ``jac``): Gaussian elimination with partial pivoting,
    in Python, as these systems are small and numpy's per-call overhead would be most of the
    cost (plain loops on floats, no slices or generators: a third of the time of a solve was
    here); raises ZeroDivisionError where J is singular."""
    rows = [jac[i * n : (i + 1) * n] for i in range(n)]
    rhs = [-x for x in r]
    for col in range(n):
        pivot, largest = col, abs(rows[col][col])
        for i in range(col + 1, n):
            size = abs(rows[i][col])
            if size > largest:
                pivot, largest = i, size
        rows[col], rows[pivot] = rows[pivot], rows[col]
        rhs[col], rhs[pivot] = rhs[pivot], rhs[col]
        head, diagonal, b = rows[col], rows[col][col], rhs[col]
        for i in range(col + 1, n):
            row = rows[i]
            factor = row[col] / diagonal
            for k in range(col + 1, n):
                row[k] -= factor * head[k]
            rhs[i] -= factor * b
    step = [0.0] * n
    for i in range(n - 1, -1, -1):
        row, total = rows[i], rhs[i]
        for k in range(i + 1, n):
            total -= row[k] * step[k]
        step[i] = total / row[i]
    return step


class _Newton:
    """Newton's method for one implicit system, on floats and on arrays."""

    def __init__(self, name: str, description: str, n: int, arg_names: list[str],
                 scalar: tuple[object, object], vector: object,
                 guess: list[float]) -> None:  # fmt: skip
        self.name = name
        self.description = description
        self.n = n
        self.arg_names = arg_names
        self.scalar = scalar
        self.vector = vector
        self.guess = guess
        self.last = list(guess)  # warm start of the next solve on floats
        self.last_array: np.ndarray | None = None  # ... and on arrays
        self.float_cache: tuple[tuple[float, ...], list[float]] | None = None
        self.array_cache: tuple[tuple[object, ...], list[np.ndarray]] | None = None

    # -- floats ---------------------------------------------------------------------------

    def scalar_output(self, i: int) -> object:
        def value(*args: float) -> float:
            cached = self.float_cache  # (arguments, solution), replaced whole: thread-safe
            if cached is None or cached[0] != args:
                cached = self.float_cache = (args, self.solve_floats(args))
            return cached[1][i]

        value.__name__ = f"{self.name}_z{i}"
        return value

    def _floats(self, z: list[float], args: tuple[float, ...]) -> tuple[list, list]:
        """The residuals and their magnitudes at z."""
        n = self.n
        out = self.scalar[0](0.0, [*z, *args], (), ())  # type: ignore[operator]
        return list(out[:n]), list(out[n:])

    def _jacobian(self, z: list[float], args: tuple[float, ...]) -> list[float]:
        """dF/dz at z, row by row."""
        return list(self.scalar[1](0.0, [*z, *args], (), ()))  # type: ignore[operator]

    @staticmethod
    def _measures(r: list[float], mag: list[float], weight: list[float]) -> tuple[float, bool]:
        """The merit max |F_i| / w_i of the line search (inf if not finite), with w the
        magnitudes at the start of the solve (fixed: a weighted norm, on which the Newton
        step, which shrinks every F_i by (1 - lambda) to first order, descends), and whether
        every residual is at its rounding level."""
        merit = 0.0
        converged = True
        for ri, mi, wi in zip(r, mag, weight, strict=True):
            if not math.isfinite(ri):
                return math.inf, False
            merit = max(merit, abs(ri) / wi)
            converged = converged and abs(ri) <= RESIDUAL_TOLERANCE * mi
        return merit, converged

    def solve_floats(self, args: tuple[float, ...]) -> list[float]:
        for start in (self.last, self.guess):
            z = self._newton_floats(list(start), args)
            if z is not None:
                self.last = z
                return z
        raise ImplicitSolveError(self.description, dict(zip(self.arg_names, args, strict=False)))

    def _newton_floats(self, z: list[float], args: tuple[float, ...]) -> list[float] | None:
        n = self.n
        try:
            r, mag = self._floats(z, args)
        except (ArithmeticError, ValueError):
            return None
        weight = [m if m > 0.0 and math.isfinite(m) else 1.0 for m in mag]
        merit, converged = self._measures(r, mag, weight)
        for _ in range(MAX_ITERATIONS):
            if converged:
                return z
            if not math.isfinite(merit):
                return None
            try:
                step = _newton_step(self._jacobian(z, args), r, n)
            except (ArithmeticError, ValueError):  # a singular or non-finite Jacobian
                return None
            if not all(math.isfinite(s) for s in step):
                return None
            if all(abs(s) <= STEP_TOLERANCE * abs(zi) for s, zi in zip(step, z, strict=True)):
                return [zi + s for zi, s in zip(z, step, strict=True)]
            lam = 1.0
            for _ in range(MAX_HALVINGS):
                trial = [zi + lam * si for zi, si in zip(z, step, strict=True)]
                try:
                    r_t, mag_t = self._floats(trial, args)
                    merit_t, converged_t = self._measures(r_t, mag_t, weight)
                except (ArithmeticError, ValueError):
                    merit_t, converged_t = math.inf, False
                if merit_t < merit or converged_t:
                    break
                lam *= 0.5
            else:
                if all(abs(s) <= STALL_STEP * abs(zi) for s, zi in zip(step, z, strict=True)):
                    return [zi + s for zi, s in zip(z, step, strict=True)]
                return None
            small = all(abs(lam * s) <= STEP_TOLERANCE * abs(zi)
                        for s, zi in zip(step, trial, strict=True))  # fmt: skip
            z, r, mag, merit, converged = trial, r_t, mag_t, merit_t, converged_t
            if small:
                return z
        return z if converged else None

    # -- arrays ---------------------------------------------------------------------------

    def numpy_output(self, i: int) -> object:
        def value(*args: object) -> np.ndarray:
            cached = self.array_cache  # (arguments, solution), replaced whole: thread-safe
            if cached is None or len(cached[0]) != len(args) or not all(
                a is b or np.array_equal(a, b) for a, b in zip(cached[0], args, strict=True)
            ):
                cached = self.array_cache = (args, self.solve_arrays(args))
            return cached[1][i]

        value.__name__ = f"{self.name}_z{i}"
        return value

    def _arrays(self, z: np.ndarray, args: tuple[np.ndarray, ...],
                weight: np.ndarray | None = None) -> tuple[np.ndarray, ...]:  # fmt: skip
        n = self.n
        with np.errstate(all="ignore"):
            out = self.vector(0.0, [*z, *args], (), ())  # type: ignore[operator]
        shape = z.shape[1:]
        values = np.array([np.broadcast_to(np.asarray(v, float), shape) for v in out])
        r, mag, jac = values[:n], values[n : 2 * n], values[2 * n :]
        if weight is None:
            weight = np.where((mag > 0) & np.isfinite(mag), mag, 1.0)
        with np.errstate(all="ignore"):
            merit = np.max(np.abs(r) / weight, axis=0)
            converged = np.all(np.abs(r) <= RESIDUAL_TOLERANCE * mag, axis=0)
        merit = np.where(np.isfinite(merit), merit, np.inf)
        return r, jac, merit, converged, weight

    def solve_arrays(self, args: tuple[object, ...]) -> list[np.ndarray]:
        arrays = tuple(np.asarray(a, dtype=float) for a in args)
        shape = np.broadcast_shapes(*(a.shape for a in arrays)) if arrays else ()
        warm = self.last_array
        starts = [np.broadcast_to(np.reshape(self.guess, (self.n, *[1] * len(shape))),
                                  (self.n, *shape)).astype(float)]  # fmt: skip
        if warm is not None and warm.shape == (self.n, *shape):
            starts.insert(0, warm.copy())
        elif len(shape) == 0:
            starts.insert(0, np.array(self.last, dtype=float))
        z = starts[0]
        done = np.zeros(shape, dtype=bool)
        for start in starts:
            z = np.where(done, z, start)
            z, done = self._newton_arrays(z, arrays, done)
            if np.all(done):
                self.last_array = z
                return list(z)
        index = np.unravel_index(int(np.argmin(done)), shape) if shape else ()
        at = {name: float(np.broadcast_to(a, shape)[index])
              for name, a in zip(self.arg_names, arrays, strict=False)}  # fmt: skip
        raise ImplicitSolveError(self.description, at)

    def _newton_arrays(self, z: np.ndarray, args: tuple[np.ndarray, ...],
                       done: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        n = self.n
        r, jac, merit, converged, weight = self._arrays(z, args)
        converged = converged | done
        alive = np.isfinite(merit) | done
        for _ in range(MAX_ITERATIONS):
            active = ~converged & alive
            if not np.any(active):
                break
            with np.errstate(all="ignore"):
                if n == 1:
                    step = -r / jac
                else:
                    matrix = np.moveaxis(jac.reshape(n, n, *jac.shape[1:]), (0, 1), (-2, -1))
                    rhs = np.moveaxis(-r, 0, -1)[..., None]
                    try:
                        solved = np.linalg.solve(matrix, rhs)[..., 0]
                    except np.linalg.LinAlgError:
                        solved = np.full(rhs.shape[:-1], np.nan)
                    step = np.moveaxis(solved, -1, 0)
            bad = active & ~np.all(np.isfinite(step), axis=0)
            active &= ~bad
            step = np.where(active, step, 0.0)
            with np.errstate(all="ignore"):
                tiny = active & np.all(np.abs(step) <= STEP_TOLERANCE * np.abs(z), axis=0)
            z = np.where(tiny, z + step, z)
            converged = converged | tiny
            active &= ~tiny
            lam = np.ones(merit.shape)
            pending = active.copy()
            trial, r_t, jac_t, merit_t, conv_t = z, r, jac, merit, converged
            for _ in range(MAX_HALVINGS):
                candidate = np.where(pending, z + lam * step, trial)
                r_c, jac_c, merit_c, conv_c, _ = self._arrays(candidate, args, weight)
                accept = pending & ((merit_c < merit) | conv_c)
                trial = np.where(accept, candidate, trial)
                r_t = np.where(accept, r_c, r_t)
                jac_t = np.where(accept, jac_c, jac_t)
                merit_t = np.where(accept, merit_c, merit_t)
                conv_t = np.where(accept, conv_c, conv_t)
                pending &= ~accept
                if not np.any(pending):
                    break
                lam = np.where(pending, lam * 0.5, lam)
            with np.errstate(all="ignore"):
                small = np.all(np.abs(lam * step) <= STEP_TOLERANCE * np.abs(trial), axis=0)
            with np.errstate(all="ignore"):
                stalled = pending & np.all(np.abs(step) <= STALL_STEP * np.abs(z), axis=0)
            trial = np.where(stalled, z + step, trial)
            converged = converged | stalled
            pending &= ~stalled
            z, r, jac, merit = trial, r_t, jac_t, merit_t
            alive &= ~(pending | bad)  # no decrease along the Newton direction: give up there
            converged = converged | (active & ~pending & (small | conv_t))
        return z, converged


__all__ = ["implicit_solution"]
