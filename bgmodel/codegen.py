"""Compile expressions to straight-line numpy code.

``compile_function`` turns a list of expressions into a Python function
``f(t, x, p, u) -> tuple`` where ``x``, ``p``, ``u`` are sequences of state, parameter and
input values. Every value may be a float or an array, so one function serves a single
scenario (x of shape (n,)), a batch of scenarios on a trailing axis (x of shape (n, k)), and
a whole output time grid at once. Each shared sub-expression is computed once (expressions are
interned). The generated source is kept on the function as ``__source__`` for inspection.
"""

from __future__ import annotations

import keyword
import re
from collections.abc import Callable, Sequence

from bgmodel.expr import FUNCTIONS, Add, Const, Expr, Func, Mul, Pow, Sym

CompiledFunction = Callable[..., tuple]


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


def compile_function(
    name: str,
    outputs: Sequence[Expr],
    states: Sequence[str],
    parameters: Sequence[str],
    inputs: Sequence[str],
) -> CompiledFunction:
    """A function ``name(t, x, p, u)`` returning the values of ``outputs`` as a tuple."""
    taken = {"t", "x", "p", "u", "np"}
    names: dict[tuple[str, str], str] = {("t", "time"): "t"}
    header: list[str] = []
    for kind, group, source in (("state", states, "x"), ("param", parameters, "p"),
                                ("input", inputs, "u")):  # fmt: skip
        idents = [_identifier(n, taken) for n in group]
        names.update({(n, kind): i for n, i in zip(group, idents, strict=True)})
        if idents:
            header.append(f"    {', '.join(idents)}, = {source}")
    body: list[str] = []
    refs: dict[int, str] = {}
    namespace: dict[str, object] = {}

    def ref(node: Expr) -> str:
        key = id(node)
        if key in refs:
            return refs[key]
        if isinstance(node, Const):
            code = repr(node.value) if node.value >= 0 else f"({node.value!r})"
            refs[key] = code
            return code
        if isinstance(node, Sym):
            ident = names.get((node.name, node.kind))
            if ident is None:
                raise ValueError(f"expression uses {node.kind} {node.name!r}, which is not given")
            refs[key] = ident
            return ident
        code = _code(node)
        temp = f"_{len(body)}"
        body.append(f"    {temp} = {code}")
        refs[key] = temp
        return temp

    def _product(factors: Sequence[Expr]) -> str:
        num = [ref(f) for f in factors if not (isinstance(f, Pow) and f.exponent < 0)]
        den = [
            ref(f.base) if f.exponent == -1 else f"{ref(f.base)} ** {-f.exponent}"
            for f in factors
            if isinstance(f, Pow) and f.exponent < 0
        ]
        text = " * ".join(num) if num else "1.0"
        return f"{text} / ({' * '.join(den)})" if den else text

    def _code(node: Expr) -> str:
        if isinstance(node, Add):
            parts = []
            for term in node.terms:
                negated = (
                    isinstance(term, Mul)
                    and isinstance(term.factors[0], Const)
                    and term.factors[0].value == -1.0
                )
                if negated:
                    parts.append(f"- {_product(term.factors[1:])}")
                else:
                    parts.append(f"+ {ref(term)}")
            return " ".join(parts).removeprefix("+ ")
        if isinstance(node, Mul):
            return _product(node.factors)
        if isinstance(node, Pow):
            return f"{ref(node.base)} ** {node.exponent}"
        if isinstance(node, Func):
            fname = f"_fn_{node.name}"
            namespace[fname] = FUNCTIONS[node.name].numpy
            return f"{fname}({ref(node.arg)})"
        raise TypeError(node)

    results = [ref(e) for e in outputs]
    source = "\n".join(
        [f"def {name}(t, x, p, u):", *header, *body, f"    return ({', '.join(results)},)"]
        if results
        else [f"def {name}(t, x, p, u):", "    return ()"]
    )
    exec(compile(source, f"<bgmodel {name}>", "exec"), namespace)
    function = namespace[name]
    function.__source__ = source  # type: ignore[attr-defined]
    return function  # type: ignore[return-value]
