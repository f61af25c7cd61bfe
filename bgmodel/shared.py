"""Shared sub-expressions of printed equations, named once so that the equations stay readable.

Eliminating storage in derivative causality and solving algebraic loops substitutes whole
expressions into one another: the soft-contact robot's ten state equations printed as 10 kB,
the same sums up to eight times over. As a compiler's common-subexpression elimination does
for code, :func:`share_subexpressions` names, for the reader, every sub-expression that the
printed equations would spell out at least twice and that is large (``MIN_NODES`` or more
nodes when written out): x1, x2, ..., each defined once in terms of the names before it.

Expressions are interned (``bgmodel.expr``): equal sub-expressions are one node, so the DAG of
the equations has each candidate once. Visiting it parents first, a node's count is the number
of times the printed text would contain it: 1 per root, and per parent the parent's count, or
1 if the parent is itself named (its definition is printed once). A node is named when it is
not a root, counts at least 2 and is large; its name replaces it everywhere, its definition
included in the definitions of the larger names around it.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from bgmodel.expr import Expr, Substitution, Sym, children, postorder, symbol, symbols_in

MIN_NODES = 8
"""The smallest sub-expression (nodes written out: symbols, numbers, operations) given a name:
a name saves little on less, and a reader follows it less easily than the few symbols."""
PREFIXES = ("x", "w", "z")
"""Names x1, x2, ..., or with the first letter that no symbol of the equations uses that way."""


@dataclass(frozen=True)
class SharedExpressions:
    """Equations written with named shared sub-expressions.

    Attributes:
        definitions: (name, definition) pairs, each definition in terms of earlier names only.
        roots: the equations' right-hand sides in terms of the names.
    """

    definitions: tuple[tuple[Sym, Expr], ...]
    roots: tuple[Expr, ...]


def share_subexpressions(roots: Sequence[Expr], min_nodes: int = MIN_NODES) -> SharedExpressions:
    """The ``roots`` with each large sub-expression they repeat named once (module docstring)."""
    order = postorder(roots)
    written = _written_sizes(order)
    counts = dict.fromkeys(order, 0)
    for root in roots:
        counts[root] += 1
    tops = set(roots)
    named: set[Expr] = set()
    for node in reversed(order):  # parents before children
        if node not in tops and counts[node] >= 2 and written[node] >= min_nodes:
            named.add(node)
        weight = 1 if node in named else counts[node]
        for child in children(node):
            counts[child] += weight
    prefix = _free_prefix(roots)
    rename = Substitution({})
    definitions = []
    for node in (n for n in order if n in named):  # children before parents
        (definition,) = rename([node])
        name = symbol(f"{prefix}{len(definitions) + 1}", "signal")
        definitions.append((name, definition))
        rename.add(node, name)
    return SharedExpressions(tuple(definitions), tuple(rename(list(roots))))


def _written_sizes(order: Sequence[Expr]) -> dict[Expr, int]:
    """Each node's size written out in full (every shared node counted at each use)."""
    size: dict[Expr, int] = {}
    for node in order:
        size[node] = 1 + sum(size[child] for child in children(node))
    return size


def _free_prefix(roots: Sequence[Expr]) -> str:
    """The first of ``PREFIXES`` that no symbol name of the form prefix + digits uses."""
    names = {s.name for root in roots for s in symbols_in(root)}
    for prefix in PREFIXES:
        pattern = re.compile(re.escape(prefix) + r"\d+")
        if not any(pattern.fullmatch(name) for name in names):
            return prefix
    raise ValueError(f"every prefix of {PREFIXES} names a symbol of the equations")
