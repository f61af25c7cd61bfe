"""Compile expressions to straight-line Python code, in two flavours.

``compile_function`` turns a list of expressions into ``Compiled``: a ``prepare(p)`` step that
computes, once per parameter set, every sub-expression that depends on parameters only
(products and sums of parameters are folded there, e.g. ``-R/L`` in ``-R*p_L/L``), and an
``evaluate(t, x, c, u)`` step for the rest, where ``c`` is what ``prepare`` returned.

- ``numpy`` flavour: every value may be a float or an array, so one function serves a single
  scenario (x of shape (n,)), a batch of scenarios on a trailing axis (x of shape (n, k)), and
  a whole output time grid at once.
- ``scalar`` flavour: Python floats and the ``math`` module, for the unbatched right-hand side
  that solvers call thousands of times (numpy's per-call overhead dominates there). Division by
  zero and overflow raise there; callers fall back to the numpy flavour, which gives inf/NaN.

Each shared sub-expression is computed once (expressions are interned). The generated sources
are kept as ``Compiled.source`` for inspection.
"""

from __future__ import annotations

import keyword
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from types import CodeType
from typing import Literal

import numpy as np

from bgmodel.expr import Add, Const, Expr, Func, Mul, Piecewise, Pow, Sym, only_parameters

Flavour = Literal["numpy", "scalar"]
CompiledFunction = Callable[..., tuple]


@dataclass(frozen=True)
class Compiled:
    """Compiled expressions: ``evaluate(t, x, prepare(p), u)`` returns their values.

    The evaluate step is compiled by Python on first use: a right-hand side run as machine
    code (``bgmodel.native``, which translates ``evaluate_source``) never needs it, and
    Python's compiler costs about as much as generating the code."""

    prepare: Callable[[Sequence[object]], tuple]
    prepare_source: str
    evaluate_source: str
    name: str
    """The evaluate step's function name in its source."""
    namespace: dict[str, object] = field(repr=False, compare=False)
    """What the sources' names refer to (the functions they call, and they themselves)."""

    @cached_property
    def evaluate(self) -> CompiledFunction:
        """``evaluate(t, x, c, u)``, ``c`` what ``prepare`` returned."""
        exec(_bytecode(self.evaluate_source, self.name), self.namespace)
        return self.namespace[self.name]  # type: ignore[return-value]

    @property
    def source(self) -> str:
        """Both steps' Python, for inspection."""
        return self.prepare_source + "\n\n\n" + self.evaluate_source

    def __call__(self, t: object, x: object, p: Sequence[object], u: Sequence[object]) -> tuple:
        """All in one call, from raw parameter values."""
        return self.evaluate(t, x, self.prepare(p), u)

    @property
    def evaluate_lines(self) -> int:
        """Lines of the evaluate step's source (its cost per call, roughly)."""
        return len(self.evaluate_source.splitlines())


def _identifier(name: str, taken: set[str]) -> str:
    ident = re.sub(r"\W", "_", name)
    if not ident or ident[0].isdigit() or keyword.iskeyword(ident):
        ident = "v_" + ident
    base, n = ident, 1
    while ident in taken:
        n += 1
        ident = f"{base}_{n}"
    taken.add(ident)
    return ident


def real_power(base: float, exponent: float) -> float:
    """base ** exponent on floats, NaN (as numpy) where it is not real."""
    if base < 0.0:
        return math.nan
    if base == 0.0 and exponent < 0.0:
        return math.inf
    return math.pow(base, exponent)


_BYTECODE: dict[str, CodeType] = {}
"""Python's compilation of each generated source, by its text: a model's two flavours are the
same text where nothing differs between them (no real power, no piecewise; a function's
implementation is bound in the namespace, not the text), and Python's compiler took almost
half of the time of code generation."""
MAX_BYTECODE = 256
"""Compiled sources kept (``_BYTECODE``) beyond which they are forgotten."""


def _bytecode(source: str, name: str) -> CodeType:
    code = _BYTECODE.get(source)
    if code is None:
        if len(_BYTECODE) >= MAX_BYTECODE:
            _BYTECODE.clear()
        code = _BYTECODE[source] = compile(source, f"<bgmodel {name}>", "exec")
    return code


def compile_function(
    name: str,
    outputs: Sequence[Expr],
    states: Sequence[str],
    parameters: Sequence[str],
    inputs: Sequence[str],
    flavour: Flavour = "numpy",
) -> Compiled:
    """Compile ``outputs`` with the argument order given by ``states``, ``parameters`` and
    ``inputs`` (names; every symbol used must be one of them, or time ``t``)."""
    return _Generator(name, states, parameters, inputs, flavour).run(outputs)


class _Generator:
    def __init__(
        self,
        name: str,
        states: Sequence[str],
        parameters: Sequence[str],
        inputs: Sequence[str],
        flavour: Flavour,
    ) -> None:
        self.name = name
        self.flavour = flavour
        self.taken = {"t", "x", "p", "u", "c"}
        self.names: dict[tuple[str, str], str] = {("t", "time"): "t"}
        self.unpack: dict[str, list[str]] = {}
        for kind, group, source in (("state", states, "x"), ("param", parameters, "p"),
                                    ("input", inputs, "u")):  # fmt: skip
            idents = [_identifier(n, self.taken) for n in group]
            self.names.update({(n, kind): i for n, i in zip(group, idents, strict=True)})
            self.unpack[source] = idents
        self.namespace: dict[str, object] = {"_where": np.where, "_rpow": real_power}
        self.prep_body: list[str] = []  # parameter-only temporaries
        self.body: list[str] = []  # the rest
        self.refs: dict[int, str] = {}
        self.hoisted: list[str] = []  # prepare's temporaries used by evaluate, in order

    # -- classification -------------------------------------------------------------------

    def _is_param(self, node: Expr) -> bool:
        return only_parameters(node)

    # -- references -----------------------------------------------------------------------

    def ref(self, node: Expr) -> str:
        """A Python expression naming ``node``'s value, emitting the code that computes it."""
        key = id(node)
        if key in self.refs:
            return self.refs[key]
        if isinstance(node, Const):
            code = repr(node.value) if node.value >= 0 else f"({node.value!r})"
            self.refs[key] = code
            return code
        if isinstance(node, Sym):
            ident = self.names.get((node.name, node.kind))
            if ident is None:
                raise ValueError(f"expression uses {node.kind} {node.name!r}, which is not given")
            self.refs[key] = ident
            return ident
        prep = self._is_param(node)
        temp = self._emit(self._code(node), prep)
        self.refs[key] = temp
        return temp

    def _emit(self, code: str, prep: bool) -> str:
        if prep:
            temp = f"_c{len(self.prep_body)}"
            self.prep_body.append(f"    {temp} = {code}")
        else:
            temp = f"_{len(self.body)}"
            self.body.append(f"    {temp} = {code}")
        return temp

    def _product(self, factors: Sequence[Expr]) -> str:
        num = [self.ref(f) for f in factors if not (isinstance(f, Pow) and f.exponent < 0)]
        den = [
            self.ref(f.base) if f.exponent == -1 else self._power(f.base, -f.exponent)
            for f in factors
            if isinstance(f, Pow) and f.exponent < 0
        ]
        text = " * ".join(num) if num else "1.0"
        return f"{text} / ({' * '.join(den)})" if den else text

    def _power(self, base: Expr, exponent: float) -> str:
        if self.flavour == "scalar" and not isinstance(exponent, int):
            return f"_rpow({self.ref(base)}, {exponent!r})"
        return f"{self.ref(base)} ** {exponent!r}"

    def _code(self, node: Expr) -> str:
        if isinstance(node, Add):
            terms = list(node.terms)
            fixed = [t for t in terms if self._is_param(t)]
            if len(fixed) > 1 and len(fixed) < len(terms):  # fold the parameter-only terms
                folded = self._emit(self._sum(fixed), prep=True)
                return f"{folded} + {self._sum([t for t in terms if not self._is_param(t)])}"
            return self._sum(terms)
        if isinstance(node, Mul):
            factors = list(node.factors)
            fixed = [f for f in factors if self._is_param(f)]
            if len(fixed) > 1 and len(fixed) < len(factors):  # fold the parameter-only factors
                folded = self._emit(self._product(fixed), prep=True)
                return f"{folded} * {self._product([f for f in factors if not self._is_param(f)])}"
            return self._product(factors)
        if isinstance(node, Pow):
            return self._power(node.base, node.exponent)
        if isinstance(node, Func):
            function = node.function
            fname = _identifier(f"_fn_{function.name}_{function.version}", set())
            impl = function.numpy
            if self.flavour == "scalar" and function.scalar is not None:
                impl = function.scalar
            self.namespace[fname] = impl
            return f"{fname}({', '.join(self.ref(a) for a in node.args)})"
        if isinstance(node, Piecewise):
            text = self.ref(node.otherwise)
            for value, cond in reversed(list(zip(node.values, node.conditions, strict=True))):
                test = f"{self.ref(cond.lhs)} {cond.op} {self.ref(cond.rhs)}"
                if self.flavour == "scalar":
                    text = f"({self.ref(value)} if {test} else {text})"
                else:
                    text = f"_where({test}, {self.ref(value)}, {text})"
            return text
        raise TypeError(node)

    def _sum(self, terms: Sequence[Expr]) -> str:
        parts = []
        for term in terms:
            negated = (
                isinstance(term, Mul)
                and isinstance(term.factors[0], Const)
                and term.factors[0].value == -1.0
                and not any(self._is_param(f) for f in term.factors[1:])
            )
            if negated:
                parts.append(f"- {self._product(term.factors[1:])}")
            else:
                parts.append(f"+ {self.ref(term)}")
        return " ".join(parts).removeprefix("+ ")

    # -- the whole function ---------------------------------------------------------------

    def run(self, outputs: Sequence[Expr]) -> Compiled:
        results = [self.ref(e) for e in outputs]
        # Names the evaluate step reads from prepare: parameters and prepared temporaries.
        body_text = "\n".join([*self.body, f"    return ({', '.join(results)},)"])
        used = set(re.findall(r"\b\w+\b", body_text))
        params = [i for i in self.unpack["p"] if i in used]
        prepared = [f"_c{i}" for i in range(len(self.prep_body)) if f"_c{i}" in used]
        handed = [*params, *prepared]
        prep_lines = [f"def prepare_{self.name}(p):"]
        if self.unpack["p"]:
            prep_lines.append(f"    {', '.join(self.unpack['p'])}, = p")
        prep_lines += self.prep_body
        prep_lines.append(f"    return ({', '.join(handed)},)" if handed else "    return ()")
        eval_lines = [f"def {self.name}(t, x, c, u):"]
        for source, idents in (("x", self.unpack["x"]), ("c", handed), ("u", self.unpack["u"])):
            if idents:
                eval_lines.append(f"    {', '.join(idents)}, = {source}")
        eval_lines += self.body
        eval_lines.append(f"    return ({', '.join(results)},)" if results else "    return ()")
        prepare_source = "\n".join(prep_lines)
        exec(_bytecode(prepare_source, f"prepare_{self.name}"), self.namespace)
        return Compiled(
            self.namespace[f"prepare_{self.name}"],  # type: ignore[arg-type]
            prepare_source, "\n".join(eval_lines), self.name, self.namespace,
        )
