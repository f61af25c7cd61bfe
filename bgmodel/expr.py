"""A small symbolic expression language for bond-graph equations.

Why not sympy: deriving equations here needs only substitution, differentiation, affine solves
of small systems and printing, and must stay fast for graphs with ~100 states. Nodes are
*interned*: building the same expression twice returns the same object, so equality is
identity, substitution is memoised, and code generation gets common-subexpression elimination
for free (a node used twice is computed once).

Node kinds: ``Const``, ``Sym`` (state, parameter, input, time or unknown), ``Add``, ``Mul``,
``Pow`` (integer exponent) and ``Func`` (a named elementwise function). Build expressions with
Python operators on ``Expr`` objects and the functions ``sin``, ``cos``, ``tanh``... below.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

SymKind = Literal["state", "param", "input", "time", "signal", "unknown"]
Number = int | float

_INTERNED: weakref.WeakValueDictionary[tuple[object, ...], Expr] = weakref.WeakValueDictionary()


def _intern(cls: type[Expr], key: tuple[object, ...], *fields: object) -> Expr:
    full_key = (cls, *key)
    node = _INTERNED.get(full_key)
    if node is None:
        node = object.__new__(cls)
        node._init(*fields)
        _INTERNED[full_key] = node
    return node


class Expr:
    """Base class of expression nodes (immutable, interned)."""

    __slots__ = ("__weakref__",)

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

    def __pow__(self, exponent: int) -> Expr:
        return power(self, exponent)

    def __repr__(self) -> str:
        return to_text(self)

    # Interned nodes compare and hash by identity (the default), which is structural equality.


class Const(Expr):
    """A real constant."""

    __slots__ = ("value",)
    value: float

    def _init(self, value: float) -> None:  # type: ignore[override]
        self.value = value


class Sym(Expr):
    """A named symbol: state, parameter, input, time ``t``, detector signal or solver unknown."""

    __slots__ = ("kind", "name")
    name: str
    kind: SymKind

    def _init(self, name: str, kind: SymKind) -> None:  # type: ignore[override]
        self.name = name
        self.kind = kind


class Add(Expr):
    """A sum of two or more terms."""

    __slots__ = ("terms",)
    terms: tuple[Expr, ...]

    def _init(self, terms: tuple[Expr, ...]) -> None:  # type: ignore[override]
        self.terms = terms


class Mul(Expr):
    """A product of two or more factors (at most one ``Const``, first)."""

    __slots__ = ("factors",)
    factors: tuple[Expr, ...]

    def _init(self, factors: tuple[Expr, ...]) -> None:  # type: ignore[override]
        self.factors = factors


class Pow(Expr):
    """``base ** exponent`` with an integer exponent other than 0 and 1."""

    __slots__ = ("base", "exponent")
    base: Expr
    exponent: int

    def _init(self, base: Expr, exponent: int) -> None:  # type: ignore[override]
        self.base = base
        self.exponent = exponent


class Func(Expr):
    """An elementwise function of one argument, looked up by name in ``FUNCTIONS``."""

    __slots__ = ("arg", "name")
    name: str
    arg: Expr

    def _init(self, name: str, arg: Expr) -> None:  # type: ignore[override]
        self.name = name
        self.arg = arg


@dataclass(frozen=True)
class Function:
    """An elementwise function usable in expressions.

    Attributes:
        name: printed name (text and LaTeX).
        numpy: the vectorised implementation used by compiled code.
        derivative: d/du of the function as an expression builder, or None if unknown
            (then it cannot appear where the engine must differentiate).
        latex: LaTeX command for the name.
    """

    name: str
    numpy: Callable[[np.ndarray], np.ndarray]
    derivative: Callable[[Expr], Expr] | None = None
    latex: str = ""


FUNCTIONS: dict[str, Function] = {}
FUNCTION_BUILDERS: dict[str, Callable[[Expr | Number], Expr]] = {}


def register_function(function: Function) -> Callable[[Expr | Number], Expr]:
    """Add ``function`` to the library; returns a builder ``f(expr) -> Expr``.

    Registering a name again replaces its definition for code compiled from then on (built-in
    names cannot be redefined).
    """
    if function.name in BUILTIN_FUNCTIONS:
        raise ValueError(f"{function.name!r} is a built-in function and cannot be redefined")
    FUNCTIONS[function.name] = function

    def build(arg: Expr | Number) -> Expr:
        arg = as_expr(arg)
        if isinstance(arg, Const):
            return const(float(function.numpy(np.float64(arg.value))))
        return _intern(Func, (function.name, id(arg)), function.name, arg)

    build.__name__ = function.name
    FUNCTION_BUILDERS[function.name] = build
    return build


BUILTIN_FUNCTIONS: set[str] = set()
sin = register_function(Function("sin", np.sin, lambda u: cos(u), r"\sin"))
cos = register_function(Function("cos", np.cos, lambda u: -sin(u), r"\cos"))
tanh = register_function(Function("tanh", np.tanh, lambda u: 1 - tanh(u) ** 2, r"\tanh"))
exp = register_function(Function("exp", np.exp, lambda u: exp(u), r"\exp"))
log = register_function(Function("log", np.log, lambda u: 1 / u, r"\ln"))
sqrt = register_function(Function("sqrt", np.sqrt, lambda u: 0.5 / sqrt(u), r"\sqrt"))
sign = register_function(Function("sign", np.sign, lambda u: const(0.0), r"\operatorname{sign}"))
absolute = register_function(Function("abs", np.abs, lambda u: sign(u), r"\operatorname{abs}"))
BUILTIN_FUNCTIONS.update(FUNCTIONS)


# ----------------------------------------------------------------------------- constructors


def const(value: Number) -> Expr:
    """The constant ``value``."""
    value = float(value)
    return _intern(Const, (value,), value)


def symbol(name: str, kind: SymKind) -> Sym:
    """The symbol ``name`` of the given kind."""
    node = _intern(Sym, (name, kind), name, kind)
    assert isinstance(node, Sym)
    return node


TIME = symbol("t", "time")
ZERO = const(0.0)
ONE = const(1.0)


def as_expr(value: Expr | Number) -> Expr:
    """Wrap numbers as constants; pass expressions through."""
    if isinstance(value, Expr):
        return value
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return const(value)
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
    return _intern(Mul, tuple(id(f) for f in factors), factors)


def add(*terms: Expr) -> Expr:
    """A simplified sum: nested sums flattened, constants folded, like terms collected."""
    coefficients: dict[Expr, float] = {}
    for term in terms:
        for part in term.terms if isinstance(term, Add) else (term,):
            c, rest = _split_coefficient(part)
            coefficients[rest] = coefficients.get(rest, 0.0) + c
    kept = [scale(c, rest) for rest, c in coefficients.items() if c != 0.0 and rest is not ONE]
    if coefficients.get(ONE, 0.0) != 0.0:
        kept.append(const(coefficients[ONE]))
    if not kept:
        return ZERO
    if len(kept) == 1:
        return kept[0]
    return _intern(Add, tuple(id(t) for t in kept), tuple(kept))


def scale(c: float, e: Expr) -> Expr:
    """c * e."""
    return mul(const(c), e)


def neg(e: Expr) -> Expr:
    """-e."""
    return mul(const(-1.0), e)


def mul(*factors: Expr) -> Expr:
    """A simplified product: nested products flattened, constants folded, powers collected."""
    c = 1.0
    exponents: dict[Expr, int] = {}
    for factor in factors:
        for part in factor.factors if isinstance(factor, Mul) else (factor,):
            if isinstance(part, Const):
                c *= part.value
            elif isinstance(part, Pow):
                exponents[part.base] = exponents.get(part.base, 0) + part.exponent
            else:
                exponents[part] = exponents.get(part, 0) + 1
    if c == 0.0:
        return ZERO
    kept = tuple(power(base, n) for base, n in exponents.items() if n != 0)
    if not kept:
        return const(c)
    if c != 1.0 and len(kept) == 1 and isinstance(kept[0], Add):  # c*(a + b) = c*a + c*b
        return add(*(scale(c, t) for t in kept[0].terms))
    if c == 1.0 and len(kept) == 1:
        return kept[0]
    return _make_mul(kept if c == 1.0 else (const(c), *kept))


def power(base: Expr, exponent: int) -> Expr:
    """base ** exponent for an integer exponent."""
    if not isinstance(exponent, int):
        raise TypeError("only integer exponents are supported")
    if exponent == 0:
        return ONE
    if exponent == 1:
        return base
    if isinstance(base, Const):
        if base.value == 0.0 and exponent < 0:
            raise ZeroDivisionError("division by the constant 0 in an expression")
        return const(base.value**exponent)
    if isinstance(base, Pow):
        return power(base.base, base.exponent * exponent)
    if isinstance(base, Mul):
        return mul(*(power(f, exponent) for f in base.factors))
    return _intern(Pow, (id(base), exponent), base, exponent)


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
        return (e.arg,)
    return ()


def postorder(roots: Iterable[Expr]) -> list[Expr]:
    """Every node reachable from ``roots``, each once, children before parents."""
    order: list[Expr] = []
    seen: set[int] = set()
    for root in roots:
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
            stack.extend((child, False) for child in reversed(children(node)))
    return order


def symbols_in(e: Expr, kind: SymKind | None = None) -> set[Sym]:
    """The symbols ``e`` depends on (optionally only those of one kind)."""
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
        return FUNCTION_BUILDERS[e.name](new_children[0])
    return e


def user_function(
    name: str,
    numpy_impl: Callable[[np.ndarray], np.ndarray],
    derivative: Callable[[Expr], Expr] | None = None,
    latex: str = "",
) -> Callable[[Expr | Number], Expr]:
    """Register a user's elementwise function, e.g. a measured friction curve.

    ``numpy_impl`` must accept and return numpy arrays of any shape.
    """
    return register_function(
        Function(name, numpy_impl, derivative, latex or rf"\operatorname{{{name}}}")
    )


def substitute(roots: list[Expr], mapping: Mapping[Expr, Expr]) -> list[Expr]:
    """Each root with the keys of ``mapping`` replaced (memoised over shared nodes)."""
    done: dict[Expr, Expr] = dict(mapping)
    for node in postorder(roots):
        if node in done:
            continue
        kids = children(node)
        new_kids = tuple(done.get(k, k) for k in kids)
        done[node] = node if new_kids == kids else rebuild(node, new_kids)
    return [done.get(r, r) for r in roots]


def diff(e: Expr, var: Sym) -> Expr:
    """d e / d var."""
    memo: dict[Expr, Expr] = {}
    for node in postorder([e]):
        memo[node] = _diff_node(node, var, memo)
    return memo[e]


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
        d = memo[node.arg]
        if d is ZERO:
            return ZERO
        derivative = FUNCTIONS[node.name].derivative
        if derivative is None:
            raise ValueError(f"function {node.name!r} has no derivative; cannot differentiate it")
        return mul(derivative(node.arg), d)
    raise TypeError(node)


def solve_affine(equations: list[Expr], unknowns: list[Sym]) -> list[Expr] | None:
    """Solve z = G(z) for z when G is affine in z; None if some G is not affine.

    Each ``equations[i]`` is G_i (the right side for ``unknowns[i]``). Writes (I - A) z = b with
    A = dG/dz and b = G(0), then eliminates symbolically (Gauss-Jordan, pivoting on entries
    that are not the constant 0). Raises ZeroDivisionError when the system is structurally
    singular.
    """
    unknown_set = set(unknowns)
    zero_map: dict[Expr, Expr] = dict.fromkeys(unknowns, ZERO)
    matrix: list[list[Expr]] = []
    rhs: list[Expr] = []
    for i, g in enumerate(equations):
        row = []
        for j, z in enumerate(unknowns):
            a = diff(g, z)
            if symbols_in(a, "unknown") & unknown_set:
                return None
            row.append(add(ONE if i == j else ZERO, neg(a)))
        matrix.append(row)
        rhs.append(substitute([g], zero_map)[0])
    return _gauss_jordan(matrix, rhs)


def _gauss_jordan(matrix: list[list[Expr]], rhs: list[Expr]) -> list[Expr]:
    n = len(rhs)
    for col in range(n):
        pivot = next((r for r in range(col, n) if matrix[r][col] is not ZERO), None)
        if pivot is None:
            raise ZeroDivisionError("singular linear system")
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


# ----------------------------------------------------------------------------- printing

_GREEK = {
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "phi", "chi", "psi", "omega",
}  # fmt: skip


def _fmt_number(value: float) -> str:
    if value == int(value) and abs(value) < 1e15:
        return str(int(value))
    return f"{value:.6g}"


def to_text(e: Expr) -> str:
    """Plain-text rendering, e.g. ``(U1 - R1*p_L1/L1 - k1*p_J1/J1)``."""
    return _print(e, _TEXT)


def to_latex(e: Expr) -> str:
    """LaTeX rendering, e.g. ``U_{1} - \\frac{R_{1} p_{L1}}{L_{1}}``."""
    return _print(e, _LATEX)


@dataclass(frozen=True)
class _Style:
    times: str
    symbol: Callable[[str], str]
    frac: Callable[[str, str], str]
    func: Callable[[str, str], str]
    power: Callable[[str, int], str]
    paren: Callable[[str], str]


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


_TEXT = _Style(
    times="*",
    symbol=lambda name: name,
    frac=lambda num, den: f"{num}/{den}",
    func=lambda name, arg: f"{name}({arg})",
    power=lambda base, n: f"{base}^{n}",
    paren=lambda s: f"({s})",
)
_LATEX = _Style(
    times=" ",
    symbol=_latex_symbol,
    frac=lambda num, den: rf"\frac{{{num}}}{{{den}}}",
    func=lambda name, arg: rf"{FUNCTIONS[name].latex or name}\left({arg}\right)",
    power=lambda base, n: f"{{{base}}}^{{{n}}}",
    paren=lambda s: rf"\left({s}\right)",
)


def _print(e: Expr, style: _Style) -> str:
    if isinstance(e, Const):
        return _fmt_number(e.value)
    if isinstance(e, Sym):
        return style.symbol(e.name)
    if isinstance(e, Add):
        out = ""
        for i, term in enumerate(e.terms):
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
        return style.power(_print_factor(e.base, style), e.exponent)
    if isinstance(e, Func):
        return style.func(e.name, _print(e.arg, style))
    raise TypeError(e)


def _print_factor(e: Expr, style: _Style) -> str:
    text = _print(e, style)
    needs = isinstance(e, Add) or (isinstance(e, Const) and e.value < 0)
    return style.paren(text) if needs else text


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
    "Pow",
    "Sym",
    "absolute",
    "add",
    "as_expr",
    "const",
    "cos",
    "diff",
    "exp",
    "log",
    "mul",
    "neg",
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
