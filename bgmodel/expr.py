"""A small symbolic expression language for bond-graph equations.

Why not sympy: deriving equations here needs only substitution, differentiation, affine solves
of small systems and printing, and must stay fast for graphs with ~100 states (sympy is
50-100x slower; ``bgmodel.sympy_export`` converts to sympy for inspection and for tests).

Nodes are *interned* and *canonical*: the terms of a sum and the factors of a product are kept
in one fixed order (by ``Expr.key``), so building the same expression twice, in any order of
operands, returns the same object (``a*b - b*a`` is 0). Equality is identity, substitution is
memoised, and code generation gets common-subexpression elimination for free. Pickling or
copying an expression gives back the same interned node, so expressions cross process pools.

Node kinds: ``Const``, ``Sym`` (state, parameter, input, time, signal or unknown), ``Add``,
``Mul``, ``Pow`` (a real exponent), ``Func`` (a function of one or more arguments, bound to its
definition) and ``Piecewise``. Build expressions with Python operators on ``Expr`` objects
(``x < y`` makes a ``Relation`` for ``piecewise``) and the functions below.
"""

from __future__ import annotations

import functools
import math
import weakref
from collections.abc import Callable, Container, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

SymKind = Literal["state", "param", "input", "time", "signal", "unknown"]
Number = int | float
Key = tuple[object, ...]

_INTERNED: weakref.WeakValueDictionary[tuple[object, ...], Expr] = weakref.WeakValueDictionary()
_EPS = np.finfo(float).eps
_RESIDUE = 8 * _EPS  # a sum this small against its largest part is rounding, not a value


KIND_BITS: dict[str, int] = {
    "state": 1, "param": 2, "input": 4, "time": 8, "signal": 16, "unknown": 32,
}  # fmt: skip
"""One bit per symbol kind: ``Expr.kinds`` has the bits of every kind of symbol inside."""
DIVIDES = 64
"""A further bit of ``Expr.kinds``: the expression divides by something not constant."""


def _intern(
    cls: type[Expr], identity: tuple[object, ...], key: Key, kinds: int, *fields: object
) -> Expr:
    full = (cls, *identity)
    node = _INTERNED.get(full)
    if node is None:
        node = object.__new__(cls)
        node.key = key
        node.kinds = kinds
        node._init(*fields)
        _INTERNED[full] = node
    return node


def _kinds_of(nodes: Iterable[Expr]) -> int:
    bits = 0
    for node in nodes:
        bits |= node.kinds
    return bits


def depends_on(e: Expr, *kinds: SymKind) -> bool:
    """Whether ``e`` contains a symbol of any of ``kinds`` (constant time)."""
    mask = 0
    for kind in kinds:
        mask |= KIND_BITS[kind]
    return bool(e.kinds & mask)


def only_parameters(e: Expr) -> bool:
    """Whether ``e`` depends on parameters (and constants) only (constant time)."""
    return not e.kinds & ~(KIND_BITS["param"] | DIVIDES)


class Expr:
    """Base class of expression nodes (immutable, interned, canonical).

    ``key`` orders nodes canonically (a nested tuple, computed once); ``kinds`` has a bit per
    kind of symbol inside (see ``KIND_BITS``); equality is identity.
    """

    __slots__ = ("__weakref__", "key", "kinds")
    key: Key
    kinds: int

    def _init(self, *fields: object) -> None:
        raise NotImplementedError

    def __add__(self, other: Expr | Number) -> Expr:
        return add(self, as_expr(other))

    def __radd__(self, other: Number) -> Expr:
        return add(as_expr(other), self)

    def __sub__(self, other: Expr | Number) -> Expr:
        return add(self, neg(as_expr(other)))

    def __rsub__(self, other: Number) -> Expr:
        return add(as_expr(other), neg(self))

    def __mul__(self, other: Expr | Number) -> Expr:
        return mul(self, as_expr(other))

    def __rmul__(self, other: Number) -> Expr:
        return mul(as_expr(other), self)

    def __truediv__(self, other: Expr | Number) -> Expr:
        return mul(self, power(as_expr(other), -1))

    def __rtruediv__(self, other: Number) -> Expr:
        return mul(as_expr(other), power(self, -1))

    def __neg__(self) -> Expr:
        return neg(self)

    def __pow__(self, exponent: Number) -> Expr:
        return power(self, exponent)

    def __abs__(self) -> Expr:
        return absolute(self)

    def __lt__(self, other: Expr | Number) -> Relation:
        return Relation("<", self, as_expr(other))

    def __le__(self, other: Expr | Number) -> Relation:
        return Relation("<=", self, as_expr(other))

    def __gt__(self, other: Expr | Number) -> Relation:
        return Relation("<", as_expr(other), self)

    def __ge__(self, other: Expr | Number) -> Relation:
        return Relation("<=", as_expr(other), self)

    def __repr__(self) -> str:
        return to_text(self)

    def __copy__(self) -> Expr:
        return self

    def __deepcopy__(self, memo: dict[int, object]) -> Expr:
        return self

    # Interned nodes compare and hash by identity (the default), which is structural equality.


class Const(Expr):
    """A real constant."""

    __slots__ = ("value",)
    value: float

    def _init(self, value: float) -> None:  # type: ignore[override]
        self.value = value

    def __reduce__(self) -> tuple[object, ...]:
        return const, (self.value,)


class Sym(Expr):
    """A named symbol: state, parameter, input, time ``t``, detector signal or solver unknown."""

    __slots__ = ("kind", "name")
    name: str
    kind: SymKind

    def _init(self, name: str, kind: SymKind) -> None:  # type: ignore[override]
        self.name = name
        self.kind = kind

    def __reduce__(self) -> tuple[object, ...]:
        return symbol, (self.name, self.kind)


class Add(Expr):
    """A sum of two or more terms, in canonical order (a constant term last)."""

    __slots__ = ("terms",)
    terms: tuple[Expr, ...]

    def _init(self, terms: tuple[Expr, ...]) -> None:  # type: ignore[override]
        self.terms = terms

    def __reduce__(self) -> tuple[object, ...]:
        return add, self.terms


class Mul(Expr):
    """A product of two or more factors in canonical order (at most one ``Const``, first)."""

    __slots__ = ("factors",)
    factors: tuple[Expr, ...]

    def _init(self, factors: tuple[Expr, ...]) -> None:  # type: ignore[override]
        self.factors = factors

    def __reduce__(self) -> tuple[object, ...]:
        return mul, self.factors


class Pow(Expr):
    """``base ** exponent``, a real exponent other than 0 and 1 (an int when integral)."""

    __slots__ = ("base", "exponent")
    base: Expr
    exponent: Number

    def _init(self, base: Expr, exponent: Number) -> None:  # type: ignore[override]
        self.base = base
        self.exponent = exponent

    def __reduce__(self) -> tuple[object, ...]:
        return power, (self.base, self.exponent)


class Func(Expr):
    """A function applied to its arguments; ``function`` is the definition it was built with."""

    __slots__ = ("args", "function")
    function: Function
    args: tuple[Expr, ...]

    def _init(self, function: Function, args: tuple[Expr, ...]) -> None:  # type: ignore[override]
        self.function = function
        self.args = args

    @property
    def name(self) -> str:
        return self.function.name

    @property
    def arg(self) -> Expr:
        """The first (for most functions the only) argument."""
        return self.args[0]

    def __reduce__(self) -> tuple[object, ...]:
        return apply, (self.function, *self.args)


class Piecewise(Expr):
    """``values[i]`` where ``conditions[i]`` is the first that holds, else ``otherwise``."""

    __slots__ = ("conditions", "otherwise", "values")
    values: tuple[Expr, ...]
    conditions: tuple[Relation, ...]
    otherwise: Expr

    def _init(  # type: ignore[override]
        self, values: tuple[Expr, ...], conditions: tuple[Relation, ...], otherwise: Expr
    ) -> None:
        self.values = values
        self.conditions = conditions
        self.otherwise = otherwise

    def __reduce__(self) -> tuple[object, ...]:
        return _piecewise_from_children, (children(self), tuple(c.op for c in self.conditions))


@dataclass(frozen=True)
class Relation:
    """``lhs < rhs`` or ``lhs <= rhs``, a condition of ``piecewise`` (not a truth value)."""

    op: Literal["<", "<="]
    lhs: Expr
    rhs: Expr

    def __bool__(self) -> bool:
        raise TypeError(
            f"the relation {self} has no truth value; it is a condition for piecewise()"
        )

    def __str__(self) -> str:
        return f"{to_text(self.lhs)} {self.op} {to_text(self.rhs)}"

    def holds(self, lhs: float, rhs: float) -> bool:
        """The relation between two numbers."""
        return lhs < rhs if self.op == "<" else lhs <= rhs


@dataclass(frozen=True)
class Function:
    """A function usable in expressions.

    Attributes:
        name: printed name (text and LaTeX).
        numpy: the vectorised implementation (arrays of any shape in, same shape out).
        derivative: partial derivatives as expression builders: for one argument
            ``u -> df/du``; for several, ``(*args) -> (df/da, df/db, ...)``. None if unknown
            (the engine then falls back to finite differences where it must differentiate).
        latex: LaTeX command for the name.
        scalar: implementation on Python floats (fast path of unbatched simulation); None
            means ``numpy`` is called on floats.
        arity: number of arguments.
        version: how many definitions of this name came before (redefinition makes a new
            function; expressions built earlier keep theirs).
    """

    name: str
    numpy: Callable[..., np.ndarray]
    derivative: Callable[..., Expr | tuple[Expr, ...]] | None = None
    latex: str = ""
    scalar: Callable[..., float] | None = None
    arity: int = 1
    version: int = 0

    def partials(self, args: tuple[Expr, ...]) -> tuple[Expr, ...] | None:
        """d f / d arg_i for each argument, or None without a known derivative."""
        if self.derivative is None:
            return None
        result = self.derivative(*args)
        return tuple(result) if isinstance(result, tuple) else (result,)

    def __reduce__(self) -> tuple[object, ...]:
        if self.name in BUILTIN_FUNCTIONS and FUNCTIONS.get(self.name) is self:
            return _builtin_function, (self.name,)
        return Function, (self.name, self.numpy, self.derivative, self.latex, self.scalar,
                          self.arity, self.version)  # fmt: skip


FUNCTIONS: dict[str, Function] = {}
"""The current definition of every function name."""

BUILTIN_FUNCTIONS: set[str] = set()


def _builtin_function(name: str) -> Function:
    return FUNCTIONS[name]


def register_function(function: Function) -> Callable[..., Expr]:
    """Add ``function`` to the library; returns a builder ``f(*args) -> Expr``.

    Registering a name again defines a new function for expressions built from then on;
    expressions (and models) built earlier keep the definition they were built with. Built-in
    names cannot be redefined.
    """
    if function.name in BUILTIN_FUNCTIONS:
        raise ValueError(f"{function.name!r} is a built-in function and cannot be redefined")
    previous = FUNCTIONS.get(function.name)
    if previous is not None:
        function = Function(function.name, function.numpy, function.derivative, function.latex,
                            function.scalar, function.arity, previous.version + 1)  # fmt: skip
    FUNCTIONS[function.name] = function

    def build(*args: Expr | Number) -> Expr:
        return apply(function, *args)

    build.__name__ = function.name
    build.function = function  # type: ignore[attr-defined]
    return build


def apply(function: Function, *args: Expr | Number) -> Expr:
    """``function(*args)``, folded to a constant when every argument is one."""
    if len(args) != function.arity:
        raise TypeError(f"{function.name}() takes {function.arity} argument(s), got {len(args)}")
    exprs = tuple(as_expr(a) for a in args)
    if all(isinstance(a, Const) for a in exprs):
        with np.errstate(all="ignore"):
            value = function.numpy(*(np.float64(a.value) for a in exprs))  # type: ignore[union-attr]
        return const(float(value))
    key = (2, function.name, function.version, tuple(a.key for a in exprs))
    return _intern(Func, (function, *map(id, exprs)), key, _kinds_of(exprs), function, exprs)


def _safe(f: Callable[[float], float]) -> Callable[[float], float]:
    """A math function returning NaN outside its domain, as numpy does (no exception)."""

    def safe(u: float) -> float:
        try:
            return f(u)
        except ValueError:
            return math.nan

    safe.__name__ = f.__name__
    return safe


def _scalar_sign(u: float) -> float:
    return (u > 0.0) - (u < 0.0) if u == u else math.nan


def _scalar_log(u: float) -> float:
    if u > 0.0:
        return math.log(u)
    return -math.inf if u == 0.0 else math.nan


def _builtin(function: Function) -> Callable[..., Expr]:
    build = register_function(function)
    BUILTIN_FUNCTIONS.add(function.name)
    return build


sin = _builtin(Function("sin", np.sin, lambda u: cos(u), r"\sin", math.sin))
cos = _builtin(Function("cos", np.cos, lambda u: -sin(u), r"\cos", math.cos))
tanh = _builtin(Function("tanh", np.tanh, lambda u: 1 - tanh(u) ** 2, r"\tanh", math.tanh))
exp = _builtin(Function("exp", np.exp, lambda u: exp(u), r"\exp", math.exp))
log = _builtin(Function("log", np.log, lambda u: 1 / u, r"\ln", _scalar_log))
sqrt = _builtin(Function("sqrt", np.sqrt, lambda u: 0.5 / sqrt(u), r"\sqrt", _safe(math.sqrt)))
sign = _builtin(
    Function("sign", np.sign, lambda u: const(0.0), r"\operatorname{sign}", _scalar_sign)
)
absolute = _builtin(Function("abs", np.abs, lambda u: sign(u), r"\left|\cdot\right|", abs))


def _max_partials(a: Expr, b: Expr) -> tuple[Expr, Expr]:
    return piecewise((1, a >= b), otherwise=0), piecewise((0, a >= b), otherwise=1)


def _min_partials(a: Expr, b: Expr) -> tuple[Expr, Expr]:
    return piecewise((1, a <= b), otherwise=0), piecewise((0, a <= b), otherwise=1)


maximum = _builtin(Function("max", np.maximum, _max_partials, r"\max", max, arity=2))
minimum = _builtin(Function("min", np.minimum, _min_partials, r"\min", min, arity=2))


# ----------------------------------------------------------------------------- constructors


def const(value: Number) -> Expr:
    """The constant ``value`` (finite)."""
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"constants in expressions must be finite, got {value}")
    if value == 0.0:
        value = 0.0  # one zero, not two
    return _intern(Const, (value,), (0, value), 0, value)


def symbol(name: str, kind: SymKind) -> Sym:
    """The symbol ``name`` of the given kind."""
    node = _intern(Sym, (name, kind), (1, name, kind), KIND_BITS[kind], name, kind)
    assert isinstance(node, Sym)
    return node


TIME = symbol("t", "time")
ZERO = const(0.0)
ONE = const(1.0)


def as_expr(value: Expr | Number) -> Expr:
    """Wrap numbers as constants; pass expressions through."""
    if isinstance(value, Expr):
        return value
    if isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool):
        return const(float(value))
    raise TypeError(f"cannot use {value!r} in an expression")


def _split_coefficient(term: Expr) -> tuple[float, Expr]:
    """term = coefficient * rest, with rest free of a leading constant."""
    if isinstance(term, Const):
        return term.value, ONE
    if isinstance(term, Mul) and isinstance(term.factors[0], Const):
        rest = term.factors[1:]
        return term.factors[0].value, rest[0] if len(rest) == 1 else _make_mul(rest)
    return 1.0, term


def _make_mul(factors: tuple[Expr, ...]) -> Expr:
    """A product node of factors already canonical (sorted, constant first)."""
    key = (5, tuple(f.key for f in factors))
    return _intern(Mul, tuple(map(id, factors)), key, _kinds_of(factors), factors)


def _snap(c: float) -> float:
    """Coefficients within rounding of +-1 are +-1 (so ``x * (1/3) * 3`` is ``x``)."""
    if abs(abs(c) - 1.0) <= 4 * _EPS:
        return math.copysign(1.0, c)
    return c


def add(*terms: Expr) -> Expr:
    """A simplified sum: nested sums flattened, like terms collected (a coefficient that is
    only rounding residue of its parts, e.g. 0.1 + 0.2 - 0.3, is zero), canonical order."""
    coefficients: dict[Expr, float] = {}
    largest: dict[Expr, float] = {}
    for term in terms:
        for part in term.terms if isinstance(term, Add) else (term,):
            c, rest = _split_coefficient(part)
            coefficients[rest] = coefficients.get(rest, 0.0) + c
            largest[rest] = max(largest.get(rest, 0.0), abs(c))
    ordered: list[tuple[Key, Expr]] = []
    constant = 0.0
    for rest, c in coefficients.items():
        if abs(c) <= _RESIDUE * largest[rest]:
            continue
        if rest is ONE:
            constant = c
        else:
            ordered.append((rest.key, scale(_snap(c), rest)))
    if len(ordered) > 1:
        ordered.sort(key=lambda pair: pair[0])
    kept = [term for _, term in ordered]
    if constant:
        kept.append(const(constant))
    if not kept:
        return ZERO
    if len(kept) == 1:
        return kept[0]
    key = (4, tuple(t.key for t in kept))
    return _intern(Add, tuple(map(id, kept)), key, _kinds_of(kept), tuple(kept))


def scale(c: float, e: Expr) -> Expr:
    """c * e (fast for the common shapes of e)."""
    if c == 1.0:
        return e
    if c == 0.0:
        return ZERO
    if isinstance(e, (Sym, Func, Pow, Piecewise)):
        return _make_mul((const(c), e))
    if isinstance(e, Mul) and not isinstance(e.factors[0], Const):
        return _make_mul((const(_snap(c)), *e.factors))
    return mul(const(c), e)


def neg(e: Expr) -> Expr:
    """-e."""
    return mul(const(-1.0), e)


def mul(*factors: Expr) -> Expr:
    """A simplified product: nested products flattened, constants folded, powers of a common
    base collected, canonical order."""
    c = 1.0
    exponents: dict[Expr, Number] = {}
    original: dict[Expr, Expr | None] = {}  # the part itself while its base appeared once
    for factor in factors:
        for part in factor.factors if isinstance(factor, Mul) else (factor,):
            if isinstance(part, Const):
                c *= part.value
                continue
            base, n = (part.base, part.exponent) if isinstance(part, Pow) else (part, 1)
            if base in exponents:
                exponents[base] += n
                original[base] = None
            else:
                exponents[base] = n
                original[base] = part
    if c == 0.0:
        return ZERO
    c = _snap(c)
    kept_list: list[Expr] = []
    for base, n in exponents.items():
        if n == 0:
            continue
        p = original[base] or power(base, n)
        if isinstance(p, (Const, Mul)):  # (x^0.5)^2 collected back to x: combine again
            return mul(const(c), *(power(b, k) for b, k in exponents.items() if k != 0))
        kept_list.append(p)
    if not kept_list:
        return const(c)
    if c != 1.0 and len(kept_list) == 1 and isinstance(kept_list[0], Add):  # c*(a+b) = ca+cb
        return add(*(scale(c, t) for t in kept_list[0].terms))
    if c == 1.0 and len(kept_list) == 1:
        return kept_list[0]
    if len(kept_list) > 1:
        kept_list.sort(key=_key)
    return _make_mul(tuple(kept_list) if c == 1.0 else (const(c), *kept_list))


def _key(e: Expr) -> Key:
    return e.key


def _normal_exponent(exponent: Number) -> Number:
    if isinstance(exponent, bool) or not isinstance(exponent, (int, float, np.number)):
        raise TypeError(f"exponents must be numbers, got {exponent!r}")
    value = float(exponent)
    if not math.isfinite(value):
        raise ValueError(f"exponents must be finite, got {value}")
    return int(value) if value.is_integer() else value


def power(base: Expr, exponent: Number) -> Expr:
    """base ** exponent for a real exponent (``x ** 0.5`` is defined for x >= 0)."""
    n = _normal_exponent(exponent)
    if n == 0:
        return ONE
    if n == 1:
        return base
    integral = isinstance(n, int)
    if isinstance(base, Const):
        if base.value == 0.0 and n < 0:
            raise ZeroDivisionError("division by the constant 0 in an expression")
        if base.value < 0.0 and not integral:
            raise ValueError(f"({base.value}) ** {n} is not real")
        return const(base.value**n)
    if isinstance(base, Pow) and integral:  # (x^a)^n = x^(a n) for integer n
        return power(base.base, base.exponent * n)
    if isinstance(base, Mul) and integral:  # (a b)^n = a^n b^n for integer n
        return mul(*(power(f, n) for f in base.factors))
    kinds = base.kinds | DIVIDES if n < 0 else base.kinds
    return _intern(Pow, (id(base), n), (*base.key, n), kinds, base, n)


def piecewise(*pieces: tuple[Expr | Number, Relation], otherwise: Expr | Number) -> Expr:
    """The value of the first piece whose condition holds, else ``otherwise``.

    Example: ``piecewise((-1.0, x < 0), (x, x < 1), otherwise=1.0)`` clips x to [-1, 1]
    (as the derivative of a piecewise law, the jumps at the boundaries are ignored).
    """
    values: list[Expr] = []
    conditions: list[Relation] = []
    for piece in pieces:
        if not (isinstance(piece, tuple) and len(piece) == 2 and isinstance(piece[1], Relation)):
            raise TypeError(f"each piece must be (value, condition such as x < 0), got {piece!r}")
        value, condition = as_expr(piece[0]), piece[1]
        if isinstance(condition.lhs, Const) and isinstance(condition.rhs, Const):
            if condition.holds(condition.lhs.value, condition.rhs.value):
                otherwise = value  # always holds: later pieces never apply
                break
            continue  # never holds
        values.append(value)
        conditions.append(condition)
    rest = as_expr(otherwise)
    while values and values[-1] is rest:  # a last piece equal to the default adds nothing
        values.pop()
        conditions.pop()
    if not values:
        return rest
    parts: list[Expr] = []
    for v, c in zip(values, conditions, strict=True):
        parts += [v, c.lhs, c.rhs]
    parts.append(rest)
    ops = tuple(c.op for c in conditions)
    key = (3, tuple(p.key for p in parts), ops)
    return _intern(Piecewise, (*map(id, parts), ops), key, _kinds_of(parts), tuple(values),
                   tuple(conditions), rest)  # fmt: skip


def _piecewise_from_children(kids: tuple[Expr, ...], ops: tuple[str, ...]) -> Expr:
    pieces = [
        (kids[3 * i], Relation(op, kids[3 * i + 1], kids[3 * i + 2]))  # type: ignore[arg-type]
        for i, op in enumerate(ops)
    ]
    return piecewise(*pieces, otherwise=kids[-1])


# ----------------------------------------------------------------------------- traversal


def children(e: Expr) -> tuple[Expr, ...]:
    """The direct sub-expressions of ``e``."""
    if isinstance(e, Add):
        return e.terms
    if isinstance(e, Mul):
        return e.factors
    if isinstance(e, Pow):
        return (e.base,)
    if isinstance(e, Func):
        return e.args
    if isinstance(e, Piecewise):
        parts: list[Expr] = []
        for v, c in zip(e.values, e.conditions, strict=True):
            parts += [v, c.lhs, c.rhs]
        return (*parts, e.otherwise)
    return ()


def postorder(
    roots: Iterable[Expr], within: int = -1, known: Container[Expr] = ()
) -> list[Expr]:
    """Every node reachable from ``roots``, each once, children before parents; with
    ``within`` (a mask of ``KIND_BITS``), only nodes containing a symbol of those kinds; nodes
    in ``known`` are left out with everything below them (a memo's nodes, already done)."""
    order: list[Expr] = []
    seen: set[int] = set()
    for root in roots:
        if (not root.kinds & within and within != -1) or root in known:
            continue
        stack: list[tuple[Expr, bool]] = [(root, False)]
        while stack:
            node, expanded = stack.pop()
            if id(node) in seen:
                continue
            if expanded:
                seen.add(id(node))
                order.append(node)
                continue
            stack.append((node, True))
            stack.extend(
                (child, False)
                for child in reversed(children(node))
                if (within == -1 or child.kinds & within) and child not in known
            )
    return order


def symbols_in(e: Expr, kind: SymKind | None = None) -> set[Sym]:
    """The symbols ``e`` depends on (optionally only those of one kind)."""
    if kind is not None and not e.kinds & KIND_BITS[kind]:
        return set()
    return {n for n in postorder([e]) if isinstance(n, Sym) and (kind is None or n.kind == kind)}


def rebuild(e: Expr, new_children: tuple[Expr, ...]) -> Expr:
    """A node like ``e`` with other children (simplified again)."""
    if isinstance(e, Add):
        return add(*new_children)
    if isinstance(e, Mul):
        return mul(*new_children)
    if isinstance(e, Pow):
        return power(new_children[0], e.exponent)
    if isinstance(e, Func):
        return apply(e.function, *new_children)
    if isinstance(e, Piecewise):
        return _piecewise_from_children(new_children, tuple(c.op for c in e.conditions))
    return e


def user_function(
    name: str,
    numpy_impl: Callable[..., np.ndarray],
    derivative: Callable[..., Expr | tuple[Expr, ...]] | None = None,
    latex: str = "",
    *,
    arity: int = 1,
    scalar: Callable[..., float] | None = None,
) -> Callable[..., Expr]:
    """Register a user's function, e.g. a measured friction curve; returns its builder.

    ``numpy_impl`` must accept and return numpy arrays of any shape; ``derivative`` gives
    d/du (one argument) or the tuple of partials (several); ``scalar`` optionally computes
    it on Python floats faster than numpy does.
    """
    if not name.isidentifier():
        raise ValueError(f"function name {name!r} must be an identifier")
    if arity < 1:
        raise ValueError(f"function {name!r}: arity must be >= 1, got {arity}")
    function = Function(
        name, numpy_impl, derivative, latex or rf"\operatorname{{{name}}}", scalar, arity
    )
    return register_function(function)


def substitute(roots: list[Expr], mapping: Mapping[Expr, Expr]) -> list[Expr]:
    """Each root with the keys of ``mapping`` replaced (memoised over shared nodes)."""
    return Substitution(mapping)(roots)


class Substitution:
    """One mapping substituted into expressions given in several calls, each node rebuilt
    once over all of them (``substitute`` is one call): a model's groups of outputs (rows,
    bond variables, laws, energies) share most of their nodes."""

    def __init__(self, mapping: Mapping[Expr, Expr]) -> None:
        self.done: dict[Expr, Expr] = {}
        # A node holding a key holds a symbol of the key's kinds: the nodes without any of the
        # keys' kinds are left as they are, unvisited (parameter-only parts, most often).
        self.within = 0
        for key, value in mapping.items():
            self.add(key, value)

    def add(self, key: Expr, value: Expr) -> None:
        """Replace ``key`` by ``value`` too, from the next call on."""
        self.done[key] = value
        kinds = key.kinds & ~DIVIDES
        self.within = self.within | kinds if kinds and self.within != -1 else -1

    def __call__(self, roots: list[Expr]) -> list[Expr]:
        """Each root with the mapping's keys replaced."""
        done = self.done
        for node in postorder(roots, within=self.within, known=done):
            kids = children(node)
            new_kids = tuple(done.get(k, k) for k in kids)
            done[node] = node if new_kids == kids else rebuild(node, new_kids)
        return [done.get(r, r) for r in roots]


class NoDerivativeError(ValueError):
    """Differentiation met a function defined without a derivative."""


class _Derivatives(dict):  # type: ignore[type-arg]
    """Derivatives by node; a node never visited (no symbol of the variable's kind) has 0."""

    def __missing__(self, node: Expr) -> Expr:
        return ZERO


_DERIVATIVES: dict[Sym, _Derivatives] = {}
"""Every derivative taken so far, by variable and node: a Jacobian differentiates each row
by every state, rows share most of their nodes, and the graphs derived for each choice of
storage (and each stage of a study) share most of theirs, so each node's derivative is
computed once (nodes are interned: the same node is the same expression)."""
MAX_DERIVATIVES = 1_000_000
"""Remembered derivatives (``_DERIVATIVES``, all variables) beyond which they are forgotten,
so that a long session does not grow without bound."""


def diff(e: Expr, var: Sym) -> Expr:
    """d e / d var (the jumps of piecewise expressions are ignored)."""
    if sum(map(len, _DERIVATIVES.values())) > MAX_DERIVATIVES:
        _DERIVATIVES.clear()
    memo = _DERIVATIVES.setdefault(var, _Derivatives())
    # nodes without var's kind have derivative 0; those in the memo are done
    for node in postorder([e], within=var.kinds, known=memo):
        memo[node] = _diff_node(node, var, memo)
    return memo[e]


def jacobian(rows: Sequence[Expr], variables: Sequence[Sym]) -> list[list[Expr]]:
    """d rows[i] / d variables[j] for every i and j, as ``diff`` gives each.

    ``diff`` visits every node holding a symbol of the variable's kind, and a model's rows
    hold every state: here each node is visited once per variable it contains (found in one
    pass over the rows), and its derivative is remembered as ``diff`` remembers it.
    """
    if sum(map(len, _DERIVATIVES.values())) > MAX_DERIVATIVES:
        _DERIVATIVES.clear()
    bits = {var: 1 << j for j, var in enumerate(variables)}
    order = postorder(rows, within=_kinds_of(variables))
    contains: dict[Expr, int] = {}
    for node in order:
        mask = bits.get(node, 0)  # type: ignore[call-overload]
        for child in children(node):
            mask |= contains.get(child, 0)
        contains[node] = mask
    columns = []
    for var, bit in bits.items():
        memo = _DERIVATIVES.setdefault(var, _Derivatives())
        for node in order:  # a node without var has derivative 0: left out, as diff finds
            if contains[node] & bit and node not in memo:
                memo[node] = _diff_node(node, var, memo)
        columns.append([memo[row] for row in rows])
    return [list(row) for row in zip(*columns, strict=True)] if columns else [[] for _ in rows]


def _diff_node(node: Expr, var: Sym, memo: dict[Expr, Expr]) -> Expr:
    if isinstance(node, Const):
        return ZERO
    if isinstance(node, Sym):
        return ONE if node is var else ZERO
    if isinstance(node, Add):
        return add(*(memo[t] for t in node.terms))
    if isinstance(node, Mul):
        terms = []
        for i, factor in enumerate(node.factors):
            d = memo[factor]
            if d is not ZERO:
                others = node.factors[:i] + node.factors[i + 1 :]
                terms.append(mul(d, *others))
        return add(*terms) if terms else ZERO
    if isinstance(node, Pow):
        d = memo[node.base]
        if d is ZERO:
            return ZERO
        return mul(const(node.exponent), power(node.base, node.exponent - 1), d)
    if isinstance(node, Func):
        ds = [memo[a] for a in node.args]
        if all(d is ZERO for d in ds):
            return ZERO
        partials = node.function.partials(node.args)
        if partials is None:
            raise NoDerivativeError(
                f"function {node.name!r} has no derivative; cannot differentiate it"
            )
        return add(*(mul(p, d) for p, d in zip(partials, ds, strict=True) if d is not ZERO))
    if isinstance(node, Piecewise):
        pieces = [(memo[v], c) for v, c in zip(node.values, node.conditions, strict=True)]
        return piecewise(*pieces, otherwise=memo[node.otherwise])
    raise TypeError(node)


def solve_affine(equations: list[Expr], unknowns: list[Sym]) -> list[Expr] | None:
    """Solve z = G(z) for z when G is affine in z; None if some G is not affine.

    Each ``equations[i]`` is G_i (the right side for ``unknowns[i]``). Writes (I - A) z = b with
    A = dG/dz and b = G(0), then eliminates symbolically (Gauss-Jordan, pivoting on entries
    that are not the constant 0). Raises ZeroDivisionError when the system is structurally
    singular. ``solve_affine.pivots`` lists the pivots divided by (for conditioning checks).
    """
    unknown_set = set(unknowns)
    at_zero = Substitution(dict.fromkeys(unknowns, ZERO))  # b's equations share their nodes
    matrix: list[list[Expr]] = []
    rhs: list[Expr] = []
    for i, g in enumerate(equations):
        row = []
        for j, z in enumerate(unknowns):
            a = diff(g, z)
            if a.kinds & KIND_BITS["unknown"] and symbols_in(a, "unknown") & unknown_set:
                return None
            row.append(add(ONE if i == j else ZERO, neg(a)))
        matrix.append(row)
        rhs.append(at_zero([g])[0])
    return gauss_jordan(matrix, rhs)


def gauss_jordan(matrix: list[list[Expr]], rhs: list[Expr]) -> list[Expr]:
    """Solve matrix z = rhs symbolically (pivoting on entries that are not the constant 0,
    constant pivots first); ZeroDivisionError when structurally singular."""
    n = len(rhs)
    for col in range(n):
        candidates = [r for r in range(col, n) if matrix[r][col] is not ZERO]
        if not candidates:
            raise ZeroDivisionError("singular linear system")
        # prefer a constant pivot, then one free of states: fewer state-dependent divisions
        pivot = min(candidates, key=lambda r: _pivot_rank(matrix[r][col]))
        matrix[col], matrix[pivot] = matrix[pivot], matrix[col]
        rhs[col], rhs[pivot] = rhs[pivot], rhs[col]
        inv = power(matrix[col][col], -1)
        matrix[col] = [mul(a, inv) for a in matrix[col]]
        rhs[col] = mul(rhs[col], inv)
        for r in range(n):
            if r != col and matrix[r][col] is not ZERO:
                factor = matrix[r][col]
                matrix[r] = [
                    add(a, neg(mul(factor, b))) for a, b in zip(matrix[r], matrix[col], strict=True)
                ]
                rhs[r] = add(rhs[r], neg(mul(factor, rhs[col])))
    return rhs


def _pivot_rank(entry: Expr) -> int:
    if isinstance(entry, Const):
        return 0
    return 1 if only_parameters(entry) else 2


def denominators(roots: Iterable[Expr]) -> list[Expr]:
    """The bases divided by anywhere in ``roots`` (x in x ** -n), each once, in order."""
    seen: dict[Expr, None] = {}
    for node in postorder(roots, within=DIVIDES):
        if isinstance(node, Pow) and node.exponent < 0 and not isinstance(node.base, Const):
            seen.setdefault(node.base)
    return list(seen)


def positive(e: Expr) -> bool:
    """Whether ``e`` > 0 whatever real values its symbols take, by its form alone: a positive
    number, a sum of non-negative terms of which one is positive (x^2 + 1), products, powers,
    square roots and exponentials of such: a denominator that is positive cannot vanish."""
    return _lower_bound(e) == 1


@functools.lru_cache(maxsize=1 << 16)
def _lower_bound(e: Expr) -> int:
    """1: e > 0 by its form; 0: e >= 0; -1: not known. Remembered per node (nodes are
    interned): the denominators of a model share their subexpressions, and walking each
    denominator's tree anew took 15 s of a ``ddxval run``'s derivations."""
    if isinstance(e, Const):
        return 1 if e.value > 0 else 0 if e.value == 0 else -1
    if isinstance(e, Pow):
        base = _lower_bound(e.base)
        if base == 1:
            return 1
        if isinstance(e.exponent, int) and e.exponent % 2 == 0:  # x^-2 > 0 wherever finite
            return 0 if e.exponent > 0 else 1
        return 0 if base == 0 and e.exponent > 0 else -1
    if isinstance(e, (Add, Mul)):
        bounds = [_lower_bound(part) for part in (e.terms if isinstance(e, Add) else e.factors)]
        if min(bounds) < 0:
            return -1
        return max(bounds) if isinstance(e, Add) else min(bounds)
    if isinstance(e, Func) and e.function.name == "exp":
        return 1
    if isinstance(e, Func) and e.function.name in ("sqrt", "abs"):
        inner = _lower_bound(e.args[0])
        return inner if e.function.name == "sqrt" else max(inner, 0)
    return -1


# ----------------------------------------------------------------------------- printing

_GREEK = {
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "phi", "chi", "psi", "omega",
}  # fmt: skip


def _fmt_number(value: float) -> str:
    if value == int(value) and abs(value) < 1e15:
        return str(int(value))
    return f"{value:.6g}"


_ORDER: dict[Sym, int] = {}  # the state order while printing with one, else empty


def to_text(e: Expr, state_order: Iterable[Sym] = ()) -> str:
    """Plain-text rendering, e.g. ``U1 - R1*p_L1/L1 - k1*p_J1/J1``: the terms of sums in the
    order of the states they contain when ``state_order`` is given, else canonical."""
    return _print_ordered(e, _TEXT, state_order)


def to_latex(e: Expr, state_order: Iterable[Sym] = ()) -> str:
    """LaTeX rendering, e.g. ``U_{1} - \\frac{R_{1} p_{L1}}{L_{1}}`` (order as ``to_text``)."""
    return _print_ordered(e, _LATEX, state_order)


def _print_ordered(e: Expr, style: _Style, state_order: Iterable[Sym]) -> str:
    _ORDER.update({s: i for i, s in enumerate(state_order)})
    try:
        return _print(e, style)
    finally:
        _ORDER.clear()


def _reading_rank(term: Expr) -> int:
    ranks = [_ORDER[s] for s in symbols_in(term, "state") if s in _ORDER]
    return min(ranks) if ranks else -1


@dataclass(frozen=True)
class _Style:
    times: str
    symbol: Callable[[str], str]
    frac: Callable[[str, str], str]
    func: Callable[[Function, str], str]
    power: Callable[[str, Number], str]
    paren: Callable[[str], str]
    piecewise: Callable[[list[tuple[str, str]], str], str]
    relation: Callable[[str, str, str], str]


def _latex_symbol(name: str) -> str:
    head, _, tail = name.partition("_")
    if not tail:
        # split trailing digits: R1 -> R_{1}
        stem = head.rstrip("0123456789")
        digits = head[len(stem) :]
        if stem and digits:
            head, tail = stem, digits
    if head in _GREEK:
        head_tex = rf"\{head}"
    else:
        head_tex = head if len(head) == 1 else rf"\mathrm{{{head}}}"
    if tail:
        tail_tex = rf"\{tail}" if tail in _GREEK else tail.replace("_", r"\_")
        return f"{head_tex}_{{{tail_tex}}}"
    return head_tex


def _latex_func(function: Function, args: str) -> str:
    if function.name == "abs":
        return rf"\left|{args}\right|"
    return rf"{function.latex or function.name}\left({args}\right)"


_LATEX_OPS = {"<": "<", "<=": r"\le"}
_TEXT = _Style(
    times="*",
    symbol=lambda name: name,
    frac=lambda num, den: f"{num}/{den}",
    func=lambda function, args: f"{function.name}({args})",
    power=lambda base, n: f"{base}^{_fmt_number(n)}",
    paren=lambda s: f"({s})",
    piecewise=lambda pieces, rest: "piecewise("
    + ", ".join(f"({v}, {c})" for v, c in pieces)
    + f", otherwise={rest})",
    relation=lambda lhs, op, rhs: f"{lhs} {op} {rhs}",
)
_LATEX = _Style(
    times=" ",
    symbol=_latex_symbol,
    frac=lambda num, den: rf"\frac{{{num}}}{{{den}}}",
    func=_latex_func,
    power=lambda base, n: f"{{{base}}}^{{{_fmt_number(n)}}}",
    paren=lambda s: rf"\left({s}\right)",
    piecewise=lambda pieces, rest: r"\begin{cases} "
    + r" \\ ".join(f"{v} & {c}" for v, c in pieces)
    + rf" \\ {rest} & \text{{otherwise}} \end{{cases}}",
    relation=lambda lhs, op, rhs: f"{lhs} {_LATEX_OPS[op]} {rhs}",
)


def _print(e: Expr, style: _Style) -> str:
    if isinstance(e, Const):
        return _fmt_number(e.value)
    if isinstance(e, Sym):
        return style.symbol(e.name)
    if isinstance(e, Add):
        out = ""
        terms = e.terms
        if _ORDER:  # terms in the order of the states they contain (those with none first)
            terms = tuple(sorted(terms, key=_reading_rank))
        for i, term in enumerate(terms):
            c, rest = _split_coefficient(term)
            if c < 0:
                body = _print_factor(scale(-c, rest), style)
                out += f" - {body}" if i else f"-{body}"
            else:
                out += f" + {_print(term, style)}" if i else _print(term, style)
        return out
    if isinstance(e, Mul):
        return _print_mul(e, style)
    if isinstance(e, Pow):
        if e.exponent < 0:
            return style.frac("1", _print_factor(power(e.base, -e.exponent), style))
        return style.power(_print_base(e.base, style), e.exponent)
    if isinstance(e, Func):
        return style.func(e.function, ", ".join(_print(a, style) for a in e.args))
    if isinstance(e, Piecewise):
        pieces = [
            (_print(v, style), style.relation(_print(c.lhs, style), c.op, _print(c.rhs, style)))
            for v, c in zip(e.values, e.conditions, strict=True)
        ]
        return style.piecewise(pieces, _print(e.otherwise, style))
    raise TypeError(e)


def _print_factor(e: Expr, style: _Style) -> str:
    text = _print(e, style)
    needs = isinstance(e, Add) or (isinstance(e, Const) and e.value < 0)
    return style.paren(text) if needs else text


def _print_base(e: Expr, style: _Style) -> str:
    """A power's base: bracketed unless it is a symbol or a function call."""
    text = _print(e, style)
    return text if isinstance(e, (Sym, Func)) else style.paren(text)


def _print_mul(e: Mul, style: _Style) -> str:
    c = 1.0
    num: list[Expr] = []
    den: list[Expr] = []
    for f in e.factors:
        if isinstance(f, Const):
            c *= f.value
        elif isinstance(f, Pow) and f.exponent < 0:
            den.append(power(f.base, -f.exponent))
        else:
            num.append(f)
    sign_text = "-" if c < 0 else ""
    c = abs(c)
    num_parts = ([_fmt_number(c)] if c != 1.0 or not num else []) + [
        _print_factor(f, style) for f in num
    ]
    num_text = style.times.join(num_parts)
    if not den:
        return sign_text + num_text
    den_parts = [_print_factor(f, style) for f in den]
    den_text = style.times.join(den_parts)
    if style is _TEXT and len(den) > 1:
        den_text = style.paren(den_text)
    return sign_text + style.frac(num_text, den_text)


__all__ = [
    "TIME",
    "Add",
    "Const",
    "Expr",
    "Func",
    "Function",
    "Mul",
    "NoDerivativeError",
    "Piecewise",
    "Pow",
    "Relation",
    "Substitution",
    "Sym",
    "absolute",
    "add",
    "apply",
    "as_expr",
    "const",
    "cos",
    "denominators",
    "depends_on",
    "diff",
    "exp",
    "gauss_jordan",
    "jacobian",
    "log",
    "maximum",
    "minimum",
    "mul",
    "neg",
    "only_parameters",
    "piecewise",
    "positive",
    "postorder",
    "power",
    "sign",
    "sin",
    "solve_affine",
    "sqrt",
    "substitute",
    "symbol",
    "symbols_in",
    "tanh",
    "to_latex",
    "to_text",
    "user_function",
]
