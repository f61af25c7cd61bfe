"""Causality assignment: sequential (Karnopp's SCAP order) with complete backtracking.

Each bond's causality is which of its two elements *receives the effort* (the end that carries
the causal stroke); the other end receives the flow. The rules: an Se gives effort, an Sf gives
flow; a 0-junction has exactly one bond that brings its effort in, a 1-junction exactly one
that brings its flow in; a TF passes effort through (exactly one port receives it), a GY turns
it over (both ports or neither); a reaction resistor Re receives effort on both ports; an
IR-field (``bgmodel.elements.IR``) gives effort on every port: its efforts are a law of its
ports' flow derivatives, so the rest of the graph must impose their flows (derivative
causality), and a graph that cannot is refused.

The procedure, in textbook order of preference:

1. requirements: sources, Re, IR-fields, resistors whose causality is fixed (by the user, or
   a one-way law that cannot be inverted), and storage the user asked to keep a state,
   propagated through junctions and two-ports. A conflict here can be avoided by no choice:
   it is reported with the elements involved and the variable they over-determine;
2. storage elements in turn: integral causality if the rest of the graph still allows one,
   else derivative;
3. resistors: their preferred causality (resistance for linear ones, the given law's for
   nonlinear ones), else the other;
4. any bond still free: arbitrary. Steps 3 and 4 are where algebraic loops can appear, which
   the equation builder detects and solves.

Steps 2-4 are a depth-first search with propagation: a choice that leaves no valid completion
is undone and the other taken, so a graph is refused exactly when it has no valid causality,
and the first solution found is the most preferred one (storage first, in order). The search
runs separately on each part of the graph that the requirements leave unconnected, so
independent parts never multiply each other's backtracking.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Literal

from bgmodel.elements import Element
from bgmodel.errors import BondGraphError, CausalityConflictError
from bgmodel.expr import Func, as_expr, postorder, symbol
from bgmodel.graph import Bond, BondGraph

StorageCausality = Literal["integral", "derivative"]
ResistorCausality = Literal["resistance", "conductance"]
TWO_PORTS = ("TF", "MTF", "GY", "MGY", "Re")
_Requirement = tuple[Bond, str, str]
"""A bond, the element that must receive its effort, and the requirement's origin."""
_Decision = tuple[Bond, list[str], str]
"""A bond, its allowed receivers in preference order, and the choice's label."""


@dataclass(frozen=True)
class CausalGraph:
    """A bond graph with causality assigned.

    Attributes:
        graph: the bond graph.
        receiver: bond name -> name of the element that receives the bond's effort.
        storage: storage element name -> ``integral`` or ``derivative``.
        arbitrary: elements and bonds whose causality was a free choice (steps 3-4), in order.
        resistors: resistor name -> ``resistance`` (receives flow) or ``conductance``.
        fixed: resistors whose one-way law fixed their causality (it cannot be inverted).
    """

    graph: BondGraph
    receiver: dict[str, str]
    storage: dict[str, StorageCausality]
    arbitrary: tuple[str, ...]
    resistors: dict[str, ResistorCausality] = field(default_factory=dict)
    fixed: tuple[str, ...] = ()


class _ConflictError(Exception):
    """A rule broken at ``element``: ``bonds`` are the bonds that break it; ``problem`` is
    ``two`` (a junction determined twice), ``none`` (determined by none of its bonds),
    ``two-port`` (a two-port given the same variable on both ports) or ``clash`` (a bond
    required both ways; ``wanted`` is the receiver asked for the second time)."""

    def __init__(self, element: str, bonds: list[str], problem: str, wanted: str = "") -> None:
        self.element = element
        self.bonds = bonds
        self.problem = problem
        self.wanted = wanted


class _Assignment:
    """Bond causalities under construction, with propagation, an undo trail and the origin
    (the requirement or choice) of each bond's causality."""

    def __init__(self, graph: BondGraph) -> None:
        self.graph = graph
        self.receiver: dict[str, str] = {}
        self.origin: dict[str, str] = {}
        self.trail: list[str] = []
        self.attached = {name: graph.bonds_of(name) for name in graph.elements}

    def undo(self, mark: int) -> None:
        """Forget every bond assigned since the trail had length ``mark``."""
        while len(self.trail) > mark:
            name = self.trail.pop()
            del self.receiver[name]
            del self.origin[name]

    def attempt(self, bond: Bond, receiver: str, origin: str) -> _ConflictError | None:
        """Assign and propagate; on a conflict, undo it all and return the conflict."""
        mark = len(self.trail)
        try:
            self.assign(bond, receiver, origin)
        except _ConflictError as exc:
            self.undo(mark)
            return exc
        return None

    def assign(self, bond: Bond, receiver: str, origin: str) -> None:
        """Set one bond's causality and propagate its consequences (raises _ConflictError)."""
        pending = [(bond, receiver)]
        while pending:
            b, r = pending.pop()
            current = self.receiver.get(b.name)
            if current is not None:
                if current != r:
                    raise _ConflictError(r, [b.name], "clash", r)
                continue
            self.receiver[b.name] = r
            self.origin[b.name] = origin
            self.trail.append(b.name)
            for end in (b.tail, b.head):
                pending.extend(self._implied(end))

    def _implied(self, name: str) -> list[tuple[Bond, str]]:
        """Causalities forced at element ``name`` by its already-assigned bonds."""
        element = self.graph.elements[name]
        kind = element.kind
        if kind == "Re":  # receives effort on both ports
            return [(b, name) for b in self.attached[name] if b.name not in self.receiver]
        if kind in TWO_PORTS:
            bonds = self.attached[name]
            same = kind in ("GY", "MGY")  # GY: both ports alike; TF: opposite
            assigned = [b for b in bonds if b.name in self.receiver]
            if len(assigned) == 2:
                into = [self.receiver[b.name] == name for b in assigned]
                if (into[0] == into[1]) != same:
                    raise _ConflictError(name, [b.name for b in assigned], "two-port")
                return []
            if len(assigned) != 1 or len(bonds) != 2:
                return []
            free = bonds[1] if assigned[0] is bonds[0] else bonds[0]
            into = self.receiver[assigned[0].name] == name
            return [(free, name if into == same else free.other(name))]
        if kind not in ("0", "1"):
            return []
        bonds = self.attached[name]
        # 0-junction: exactly one bond brings effort in. 1-junction: exactly one brings flow in
        # (its effort goes out). "strong" bonds are those that determine the junction.
        zero = kind == "0"
        strong: list[Bond] = []
        free: list[Bond] = []
        for b in bonds:
            r = self.receiver.get(b.name)
            if r is None:
                free.append(b)
            elif (r == name) == zero:
                strong.append(b)
        if len(strong) > 1:
            raise _ConflictError(name, [b.name for b in strong], "two")
        if strong:
            return [(b, b.other(name) if zero else name) for b in free]
        if len(free) == 1:
            return [(free[0], name if zero else free[0].other(name))]
        if not free:  # every bond waits for the junction to be determined: nobody does it
            raise _ConflictError(name, [b.name for b in bonds], "none")
        return []


def invertible(law: object) -> bool:
    """Whether a one-variable law can be differentiated (and so inverted numerically): every
    function in it has a derivative."""
    body = as_expr(law(symbol("_z", "unknown")))  # type: ignore[operator]
    return all(
        node.function.derivative is not None for node in postorder([body]) if isinstance(node, Func)
    )


def _resistor_options(
    element: Element, bond: Bond, choice: ResistorCausality | None
) -> tuple[list[str], bool]:
    """Allowed receivers of a resistor's bond, preferred first, and whether a one-way law
    fixed them."""
    resistance, conductance = bond.other(element.name), element.name
    if choice is not None:
        return [resistance if choice == "resistance" else conductance], False
    if element.value is not None or (element.law and element.inverse_law):
        return [resistance, conductance], False
    if element.law is not None:  # e = law(f): resistance; conductance needs an inversion
        return ([resistance, conductance], False) if invertible(element.law) else (
            [resistance], True)  # fmt: skip
    return ([conductance, resistance], False) if invertible(element.inverse_law) else (
        [conductance], True)  # fmt: skip


def assign_causality(
    graph: BondGraph,
    *,
    keep_states: Iterable[str] = (),
    resistor_causality: Mapping[str, ResistorCausality] | None = None,
) -> CausalGraph:
    """Assign causality to every bond of ``graph``; see the module docstring.

    Args:
        keep_states: storage elements that must keep a state (integral causality), e.g. to
            pick which of two rigidly coupled inertias is independent.
        resistor_causality: resistor name -> ``resistance`` (receives flow, e = R(f)) or
            ``conductance`` (receives effort, f = R^-1(e)), fixed instead of chosen.

    Raises:
        CausalityConflictError: no causal assignment satisfies the graph's requirements.
    """
    graph.check()
    keep = list(keep_states)
    choices = dict(resistor_causality or {})
    _check_options(graph, keep, choices)
    state = _Assignment(graph)
    options_of = {
        name: _resistor_options(element, state.attached[name][0], choices.get(name))
        for name, element in graph.elements.items()
        if element.kind == "R"
    }
    fixed = _impose_requirements(graph, state, keep, options_of)
    decisions = [
        *_storage_decisions(graph, state),
        *_resistor_decisions(state, options_of),
        *_free_bond_decisions(graph),
    ]
    arbitrary = _search_each_part(graph, state, decisions, keep, fixed)
    storage = _storage_causality(graph, state)
    resistors = _resistor_causality(graph, state)
    return CausalGraph(
        graph, dict(state.receiver), storage, tuple(arbitrary), resistors, tuple(fixed)
    )


def _requirements(
    graph: BondGraph,
    state: _Assignment,
    keep: list[str],
    options_of: Mapping[str, tuple[list[str], bool]],
) -> tuple[list[_Requirement], list[str]]:
    """Step 1's causalities that no choice can avoid, in the graph's order of elements, then
    the states to keep, and the resistors whose one-way law fixed theirs: sources (an Se
    gives effort, an Sf flow), Re and IR-fields on every port, resistors with one option, a
    junction with one bond (it alone determines itself), storage asked to keep a state."""
    requirements: list[_Requirement] = []
    fixed: list[str] = []
    for name, element in graph.elements.items():
        bonds = state.attached[name]
        if element.kind == "Se":
            requirements.append((bonds[0], bonds[0].other(name), name))
        elif element.kind == "Sf":
            requirements.append((bonds[0], name, name))
        elif element.kind == "Re":
            requirements += [(b, name, name) for b in bonds]
        elif element.kind == "IR":  # derivative causality on every port: it gives effort
            requirements += [(b, b.other(name), name) for b in bonds]
        elif element.kind == "R":
            options, by_law = options_of[name]
            if len(options) == 1:
                requirements.append((bonds[0], options[0], name))
                fixed += [name] if by_law else []
        elif element.kind in ("0", "1") and len(bonds) == 1:  # it alone determines itself
            bond = bonds[0]
            requirements.append((bond, name if element.kind == "0" else bond.other(name), name))
    for name in keep:
        (bond,) = state.attached[name]
        requirements.append((bond, _integral_receiver(graph.elements[name], bond), name))
    return requirements, fixed


def _impose_requirements(
    graph: BondGraph,
    state: _Assignment,
    keep: list[str],
    options_of: Mapping[str, tuple[list[str], bool]],
) -> list[str]:
    """Step 1: assign and propagate the requirements (``_requirements``) in order; returns the
    resistors fixed by a one-way law. A conflict here can be avoided by no later choice, so it
    is refused at once, naming the requirements that meet."""
    requirements, fixed = _requirements(graph, state, keep, options_of)
    for bond, receiver, origin in requirements:
        conflict = state.attempt(bond, receiver, origin)
        if conflict is not None:
            raise _conflict_error(graph, state, conflict, origin, keep, fixed)
    return fixed


def _storage_decisions(graph: BondGraph, state: _Assignment) -> list[_Decision]:
    """Step 2: each storage element prefers integral causality (it keeps a state), else takes
    derivative causality; in the graph's order, so the first storage wins a state first."""
    decisions: list[_Decision] = []
    for element in graph.storage():
        (bond,) = state.attached[element.name]
        integral = _integral_receiver(element, bond)
        decisions.append((bond, [integral, bond.other(integral)], element.name))
    return decisions


def _resistor_decisions(
    state: _Assignment, options_of: Mapping[str, tuple[list[str], bool]]
) -> list[_Decision]:
    """Step 3: each resistor's causality, its preferred one first (``_resistor_options``)."""
    return [(state.attached[name][0], options, name) for name, (options, _) in options_of.items()]


def _free_bond_decisions(graph: BondGraph) -> list[_Decision]:
    """Step 4: any bond left free by steps 1-3 takes an arbitrary causality (where algebraic
    loops can appear; the equation builder solves them)."""
    return [(bond, [bond.head, bond.tail], f"bond {bond.name}") for bond in graph.bonds.values()]


def _search_each_part(
    graph: BondGraph,
    state: _Assignment,
    decisions: list[_Decision],
    keep: list[str],
    fixed: list[str],
) -> list[str]:
    """Steps 2-4 as one search with backtracking (``_search``), on each part of the graph the
    requirements leave unconnected; returns the free choices made (the ``arbitrary`` of
    ``CausalGraph``). A part with no valid completion is refused with its junctions and the
    last conflict met."""
    arbitrary: list[str] = []
    for part in _parts(graph, state, decisions):
        failure = _search(state, part, arbitrary)
        if failure is not None:
            error = _conflict_error(graph, state, failure[0], failure[1], keep, fixed)
            junctions = sorted({end for bond, _, _ in part for end in (bond.tail, bond.head)
                                if graph.elements[end].kind in ("0", "1")})  # fmt: skip
            raise CausalityConflictError(
                f"no valid causality: every causal assignment of the part around "
                f"{', '.join(junctions)} breaks a rule; the last one tried: "
                + str(error).removeprefix("no valid causality: "),
                error.elements,
            )
    return arbitrary


def _storage_causality(graph: BondGraph, state: _Assignment) -> dict[str, StorageCausality]:
    """What step 2's search gave each storage element: ``integral``, or ``derivative`` where
    the rest of the graph imposes its flow (I) or effort (C) and it keeps no state."""
    storage: dict[str, StorageCausality] = {}
    for element in graph.storage():
        (bond,) = state.attached[element.name]
        is_integral = state.receiver[bond.name] == _integral_receiver(element, bond)
        storage[element.name] = "integral" if is_integral else "derivative"
    return storage


def _resistor_causality(graph: BondGraph, state: _Assignment) -> dict[str, ResistorCausality]:
    """Each resistor's causality: ``conductance`` where it receives the effort, else
    ``resistance``."""
    return {
        name: "conductance" if state.receiver[state.attached[name][0].name] == name
        else "resistance"
        for name, element in graph.elements.items()
        if element.kind == "R"
    }  # fmt: skip


def _integral_receiver(element: Element, bond: Bond) -> str:
    """An integral I receives effort (and gives flow); an integral C receives flow."""
    return element.name if element.kind == "I" else bond.other(element.name)


def _check_options(graph: BondGraph, keep: list[str], choices: dict[str, str]) -> None:
    for name in keep:
        element = graph.elements.get(name)
        if element is None or element.kind not in ("C", "I"):
            raise BondGraphError(f"keep_states: {name!r} is not a C or I element of {graph.name!r}")
    for name, choice in choices.items():
        element = graph.elements.get(name)
        if element is None or element.kind != "R":
            raise BondGraphError(f"resistor_causality: {name!r} is no R element of {graph.name!r}")
        if choice not in ("resistance", "conductance"):
            raise BondGraphError(
                f"resistor_causality[{name!r}] = {choice!r}; allowed: 'resistance', 'conductance'"
            )


def _parts(
    graph: BondGraph, state: _Assignment, decisions: list[_Decision]
) -> list[list[_Decision]]:
    """The decisions grouped by the part of the graph (connected through bonds still free)
    they belong to, each part in preference order."""
    parent = {name: name for name in graph.elements}

    def find(a: str) -> str:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for bond in graph.bonds.values():
        if bond.name not in state.receiver:
            parent[find(bond.tail)] = find(bond.head)
    groups: dict[str, list[_Decision]] = {}
    for decision in decisions:
        if decision[0].name not in state.receiver:
            groups.setdefault(find(decision[0].tail), []).append(decision)
    return list(groups.values())


def _search(
    state: _Assignment, decisions: list[_Decision], arbitrary: list[str]
) -> tuple[_ConflictError, str] | None:
    """Depth-first search over ``decisions`` (options in preference order) with propagation.

    Leaves the first complete assignment in ``state`` and returns None, or undoes everything
    and returns the last conflict met (with the decision that met it).
    """
    # Stack entries: (decision index, option index taken or -1 if already set, trail mark).
    stack: list[tuple[int, int, int]] = []
    i, start = 0, 0
    last: tuple[_ConflictError, str] | None = None
    while i < len(decisions):
        bond, options, label = decisions[i]
        if bond.name in state.receiver:
            stack.append((i, -1, len(state.trail)))
            i, start = i + 1, 0
            continue
        mark = len(state.trail)
        for k in range(start, len(options)):
            conflict = state.attempt(bond, options[k], label)
            if conflict is None:
                stack.append((i, k, mark))
                i, start = i + 1, 0
                break
            last = (conflict, label)
        else:  # no option works: back to the latest decision with an untried option
            while stack:
                j, k, m = stack.pop()
                state.undo(m)
                if k >= 0 and k + 1 < len(decisions[j][1]):
                    i, start = j, k + 1
                    break
            else:
                return last
    for j, k, _ in stack:
        label = decisions[j][2]
        element = state.graph.elements.get(label)
        if k >= 0 and (element is None or element.kind == "R"):
            arbitrary.append(label)
    return None


def _field_note(graph: BondGraph, origins: list[str]) -> str:
    """Why the IR-fields among ``origins`` cannot give way (empty if there are none)."""
    fields = [graph.elements[n].label for n in origins
              if n in graph.elements and graph.elements[n].kind == "IR"]  # fmt: skip
    if not fields:
        return ""
    return (
        f"; {', '.join(fields)} needs derivative causality on every port (its efforts are a "
        "law of its flows' rates): the rest of the graph must impose each port's flow, e.g. "
        "an inertia in integral causality or a flow source on the port's 1-junction"
    )


def _conflict_error(
    graph: BondGraph,
    state: _Assignment,
    conflict: _ConflictError,
    trying: str,
    keep: list[str],
    fixed: list[str],
) -> CausalityConflictError:
    """A refusal that names the elements involved and the variable they over-determine."""
    elements = graph.elements

    def label(name: str) -> str:
        return elements[name].label if name in elements else name

    origins = sorted({state.origin.get(b, trying) for b in conflict.bonds} | {trying})
    imposers = [o for o in origins if o in elements]
    at = elements[conflict.element]
    common = "effort" if at.kind == "0" else "flow"
    if conflict.problem == "two":
        message = f"the {common} of {at.label} is imposed twice, by " + " and ".join(
            map(label, imposers or origins)
        )
    elif conflict.problem == "none":
        other = "flow" if common == "effort" else "effort"
        given = " and ".join(map(label, imposers)) or "its bonds"
        message = (
            f"nothing takes the {other} imposed by {given} at {at.label}: every bond on it "
            f"imposes {'an effort' if other == 'effort' else 'a flow'}, so nothing sets its "
            f"{common}"
        )
    elif conflict.problem == "two-port":
        variable = "effort" if at.kind in ("TF", "MTF") else "flow"
        message = f"{at.label} is given the {variable} on both ports, by " + " and ".join(
            map(label, imposers or origins)
        )
    else:  # clash: a requirement meets what earlier ones imposed on its bond
        bond = graph.bonds[conflict.bonds[0]]
        holder = trying if trying in (bond.tail, bond.head) else conflict.wanted
        other = bond.other(holder)
        variable = "flow" if conflict.wanted == holder else "effort"
        where = elements[other]
        place = (
            where.label
            if where.kind == ("0" if variable == "effort" else "1")
            else f"bond {bond.name} ({bond.tail} -> {bond.head})"
        )
        message = f"the {variable} of {place} is imposed twice, by " + " and ".join(
            map(label, imposers or origins)
        )
    message += _field_note(graph, origins)
    kept = [n for n in origins if n in keep]
    if kept:
        message += f" (keeping a state for {', '.join(map(label, kept))} requires it)"
    one_way = [n for n in origins if n in fixed]
    if one_way:
        message += (
            f"; {', '.join(map(label, one_way))} has a law for one causality only, which "
            "cannot be inverted (no derivative): give it the other law too"
        )
    return CausalityConflictError("no valid causality: " + message, tuple(imposers or origins))
