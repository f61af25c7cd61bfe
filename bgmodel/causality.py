"""Sequential causality assignment (Karnopp's SCAP).

Each bond's causality is which of its two elements *receives the effort* (the end that carries
the causal stroke); the other end receives the flow. The procedure, in textbook order:

1. sources (and resistors whose nonlinear law allows one causality only) get their required
   causality, propagated through junctions and two-ports;
2. each storage element in turn gets integral causality if it is still free (propagated); if
   that leads to a conflict it gets derivative causality instead; storage already forced by
   earlier choices keeps what it was given (integral or derivative);
3. remaining resistors get resistance causality (they receive flow), then any bond still free
   gets an arbitrary causality: both are places where algebraic loops can appear, which the
   equation builder detects and solves.

A conflict that no choice can avoid (two sources imposing one variable) is an error that names
the elements involved.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from bgmodel.errors import CausalityConflictError
from bgmodel.graph import Bond, BondGraph

StorageCausality = Literal["integral", "derivative"]


@dataclass(frozen=True)
class CausalGraph:
    """A bond graph with causality assigned.

    Attributes:
        graph: the bond graph.
        receiver: bond name -> name of the element that receives the bond's effort.
        storage: storage element name -> ``integral`` or ``derivative``.
        arbitrary: elements and bonds whose causality was a free choice (step 3), in order.
    """

    graph: BondGraph
    receiver: dict[str, str]
    storage: dict[str, StorageCausality]
    arbitrary: tuple[str, ...]


class _ConflictError(Exception):
    def __init__(self, element: str, bonds: list[str]) -> None:
        self.element = element
        self.bonds = bonds


class _Assignment:
    """Bond causalities under construction, with propagation and the origin of each choice."""

    def __init__(self, graph: BondGraph) -> None:
        self.graph = graph
        self.receiver: dict[str, str] = {}
        self.origin: dict[str, str] = {}
        self.attached = {name: graph.bonds_of(name) for name in graph.elements}

    def snapshot(self) -> tuple[dict[str, str], dict[str, str]]:
        return dict(self.receiver), dict(self.origin)

    def restore(self, snapshot: tuple[dict[str, str], dict[str, str]]) -> None:
        self.receiver, self.origin = dict(snapshot[0]), dict(snapshot[1])

    def assign(self, bond: Bond, receiver: str, origin: str) -> None:
        """Set one bond's causality and propagate its consequences (raises _ConflictError)."""
        pending = [(bond, receiver, origin)]
        while pending:
            b, r, by = pending.pop()
            current = self.receiver.get(b.name)
            if current is not None:
                if current != r:
                    raise _ConflictError(by, [b.name])
                continue
            self.receiver[b.name] = r
            self.origin[b.name] = origin
            for end in (b.tail, b.head):
                pending.extend((bb, rr, end) for bb, rr in self._implied(end))

    def _implied(self, name: str) -> list[tuple[Bond, str]]:
        """Causalities forced at element ``name`` by its already-assigned bonds."""
        element = self.graph.elements[name]
        bonds = self.attached[name]
        assigned = [b for b in bonds if b.name in self.receiver]
        free = [b for b in bonds if b.name not in self.receiver]
        if element.kind in ("TF", "MTF", "GY", "MGY"):
            same = element.kind in ("GY", "MGY")  # GY: both ports alike; TF: opposite
            if len(assigned) == 2:
                into = [self.receiver[b.name] == name for b in assigned]
                if (into[0] == into[1]) != same:
                    raise _ConflictError(name, [b.name for b in assigned])
                return []
            if len(assigned) != 1 or not free:
                return []
            into = self.receiver[assigned[0].name] == name
            return [(free[0], name if into == same else free[0].other(name))]
        if element.kind not in ("0", "1"):
            return []

        # 0-junction: exactly one bond brings effort in. 1-junction: exactly one brings flow in
        # (its effort goes out). "strong" bonds are those that determine the junction.
        def is_strong(b: Bond) -> bool:
            into = self.receiver[b.name] == name
            return into if element.kind == "0" else not into

        strong = [b for b in assigned if is_strong(b)]
        if len(strong) > 1:
            raise _ConflictError(name, [b.name for b in strong])
        weak_receiver = (lambda b: b.other(name)) if element.kind == "0" else (lambda b: name)
        strong_receiver = (lambda b: name) if element.kind == "0" else (lambda b: b.other(name))
        if strong:
            return [(b, weak_receiver(b)) for b in free]
        if len(free) == 1:
            return [(free[0], strong_receiver(free[0]))]
        if not free:  # every bond waits for the junction to be determined: nobody does it
            raise _ConflictError(name, [b.name for b in bonds])
        return []


def _required_receiver(graph: BondGraph, name: str, bond: Bond) -> str | None:
    """The receiver a source or one-law resistor demands, else None."""
    element = graph.elements[name]
    if element.kind == "Se":
        return bond.other(name)
    if element.kind == "Sf":
        return name
    if element.kind == "R" and element.value is None:
        if element.inverse_law is None:  # only e = law(f): the R must receive flow
            return bond.other(name)
        if element.law is None:  # only f = law(e): the R must receive effort
            return name
    return None


def assign_causality(graph: BondGraph) -> CausalGraph:
    """Assign causality to every bond of ``graph`` (SCAP); see the module docstring."""
    graph.check()
    state = _Assignment(graph)
    storage: dict[str, StorageCausality] = {}
    arbitrary: list[str] = []

    def conflict_error(exc: _ConflictError, trying: str) -> CausalityConflictError:
        sources = sorted({state.origin.get(b, trying) for b in exc.bonds} | {trying})
        element = graph.elements[exc.element]
        what = "effort" if element.kind == "0" else "flow"
        return CausalityConflictError(
            f"causality conflict at {element.label}: {what} imposed by "
            + " and ".join(repr(s) for s in sources),
            tuple(sources),
        )

    # 1. Sources, and resistors with a one-way law.
    for name, element in graph.elements.items():
        if element.kind in ("Se", "Sf", "R"):
            (bond,) = state.attached[name]
            required = _required_receiver(graph, name, bond)
            if required is None:
                continue
            try:
                state.assign(bond, required, name)
            except _ConflictError as exc:
                raise conflict_error(exc, name) from None

    # 2. Storage: integral if possible, else derivative.
    for element in graph.storage():
        (bond,) = state.attached[element.name]
        integral = element.name if element.kind == "I" else bond.other(element.name)
        if bond.name not in state.receiver:
            saved = state.snapshot()
            try:
                state.assign(bond, integral, element.name)
            except _ConflictError:
                state.restore(saved)
                derivative = bond.other(element.name) if element.kind == "I" else element.name
                try:
                    state.assign(bond, derivative, element.name)
                except _ConflictError as exc:
                    raise conflict_error(exc, element.name) from None
        storage[element.name] = (
            "integral" if state.receiver[bond.name] == integral else "derivative"
        )

    # 3. Resistors (resistance causality first), then any bond still free.
    choices: list[tuple[Bond, str, str]] = []
    for name, element in graph.elements.items():
        if element.kind == "R":
            (bond,) = state.attached[name]
            choices.append((bond, bond.other(name), name))
    for bond in graph.bonds.values():
        choices.append((bond, bond.head, f"bond {bond.name}"))
    for bond, preferred, label in choices:
        if bond.name in state.receiver:
            continue
        arbitrary.append(label)
        saved = state.snapshot()
        try:
            state.assign(bond, preferred, label)
        except _ConflictError:
            state.restore(saved)
            try:
                state.assign(bond, bond.other(preferred), label)
            except _ConflictError as exc:
                raise conflict_error(exc, label) from None

    return CausalGraph(graph, dict(state.receiver), storage, tuple(arbitrary))
