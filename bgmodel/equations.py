"""Explicit state equations dx/dt = f(x, u, t) derived from a causal bond graph.

Causality says, for every bond, which element computes its effort and which its flow. The
derivation asks for each state derivative (dp/dt = e of an integral I, dq/dt = f of an integral
C, d(signal integral)/dt = the signal) and recursively for every bond variable it needs, each
computed by the element that causality names. Detector signals are resolved wherever they
appear, in sources, moduli and constitutive laws alike. Three things need more than
substitution:

- **Algebraic loops**: a bond variable that, followed through the graph, needs itself. The
  recursion detects the cycle, stands in an unknown z for the variable, and afterwards solves
  z = G(x, z) symbolically when G is affine in z (it is for linear resistors and junction
  structures). A nonlinear loop that no other causality of its resistors avoids is solved by
  Newton's method inside the right-hand side (``bgmodel.implicit``); a singular one is
  refused with AlgebraicLoopError.
- **Derivative causality**: a storage element whose flow (I) or effort (C) is imposed by the
  rest of the graph is not independent. Its output, e.g. e = I df/dt, depends on accelerations
  zeta = df/dt; with f = f(x) known, zeta = grad f . dx/dt, which is affine in zeta when the
  laws are, and is then solved symbolically (else by Newton, as a nonlinear loop). The
  dependent element keeps no state: the independent state set remains.
- **IR-fields**: a multiport whose efforts are a law of its ports' flow derivatives (and flows,
  displacements) is in derivative causality on every port: each port's rate is an unknown
  zeta solved with the dependent storage's, zeta = grad f . dx/dt, by Newton where the law is
  not affine in the rates (a piecewise law: Newton on each piece, a semi-smooth Newton).
- **Inverted laws**: a resistor given only as e = phi(f) whose causality needs f (or the other
  way round) is inverted numerically (``bgmodel.inverse``).

Every state-dependent expression the equations divide by is listed in
``StateEquations.denominators`` with the elements it comes from, so that simulation can watch
it (a singular choice of independent storage must not give a quietly wrong answer).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Literal

from bgmodel.causality import CausalGraph, ResistorCausality, assign_causality
from bgmodel.elements import Element
from bgmodel.errors import AlgebraicLoopError, BondGraphError, DerivativeCausalityError
from bgmodel.expr import (
    TIME,
    Const,
    Expr,
    Mul,
    Pow,
    Substitution,
    Sym,
    add,
    apply,
    as_expr,
    denominators,
    depends_on,
    diff,
    jacobian,
    mul,
    neg,
    only_parameters,
    positive,
    power,
    scale,
    solve_affine,
    substitute,
    symbol,
    symbols_in,
    to_latex,
    to_text,
)
from bgmodel.graph import Bond, BondGraph
from bgmodel.implicit import implicit_solution
from bgmodel.inverse import inverse_function
from bgmodel.shared import share_subexpressions

Variables = Literal["energy", "co-energy"]
_SYSTEMS = itertools.count()


def _system_name(kind: str) -> str:
    """A name for a Newton-solved system, unique in the process (compiled code keys on it)."""
    return f"{kind}{next(_SYSTEMS)}"


@dataclass(frozen=True)
class StateVariable:
    """One state: an I's momentum ``p_<name>`` (or flow ``f_<name>``), a C's displacement
    ``q_<name>`` (or effort ``e_<name>``), or an integrator.

    Attributes:
        name: the state's symbol name.
        element: the storage element or integrator it belongs to.
        kind: ``momentum``, ``displacement``, ``flow``, ``effort`` or ``integrator``.
        initial: default initial value: a number, or an expression of parameters (a co-energy
            state starts at the element's initial p or q divided by its parameter).
    """

    name: str
    element: str
    kind: str
    initial: float | Expr

    @property
    def symbol(self) -> Sym:
        return symbol(self.name, "state")


@dataclass(frozen=True)
class Denominator:
    """An expression the state equations divide by.

    Attributes:
        expr: the expression.
        elements: the elements whose equations divide by it.
        why: one sentence for error messages (what divides, what the user can do).
        varies: whether it depends on states, inputs or time (else on parameters only).
    """

    expr: Expr
    elements: tuple[str, ...]
    why: str
    varies: bool


@dataclass
class StateEquations:
    """Explicit state equations of a bond graph, every expression in states, parameters,
    inputs and time only.

    Attributes:
        name: the graph's name.
        states: the independent states, in order.
        derivatives: dx/dt for each state, same order.
        efforts, flows: every bond's effort and flow, by bond name.
        signals: every detector's signal, by detector name.
        stored_energy: energy in each storage element (None if a nonlinear law gave none).
        source_power: power delivered by each source (out of it).
        dissipated_power: power into each resistor (and reaction resistor, and IR-field: the
            power it takes, stored in its inertial part or dissipated).
        parameters: default values of every parameter.
        inputs: the input signals (source values supplied as functions of time) and defaults
            (None for the derivative of an input: ``simulate`` takes it from the input).
        input_rates: inputs that are the time derivative of another input, -> that input
            (dependent storage driven by a time-varying source needs them).
        laws: what each element's law computes (sources, resistors, storage, two-ports), in
            states, parameters, inputs and time: where a NaN is traced back to.
        storage: each storage element's energy variable (p of an I, q of a C), integral or
            dependent.
        denominators: what the derivatives divide by, and what any output divides by that
            depends on parameters only (checked once per simulation).
        dependent: storage elements in derivative causality (eliminated).
        loops: bonds whose variables formed algebraic loops (solved).
        inverted: resistors whose law is inverted numerically.
        newton: the implicit systems solved by Newton's method inside the equations
            (nonlinear algebraic loops, nonlinear eliminations of dependent storage).
        causality: the causal graph the equations were derived from.
        options: the ``derive_equations`` options they were derived with (``keep_states``,
            ``resistor_causality``, ``variables``), to derive other choices alike.
    """

    name: str
    states: list[StateVariable]
    derivatives: list[Expr]
    efforts: dict[str, Expr]
    flows: dict[str, Expr]
    signals: dict[str, Expr]
    stored_energy: dict[str, Expr | None]
    source_power: dict[str, Expr]
    dissipated_power: dict[str, Expr]
    parameters: dict[str, float]
    inputs: dict[str, object]
    input_rates: dict[str, str] = field(default_factory=dict)
    laws: dict[str, tuple[Expr, ...]] = field(default_factory=dict)
    storage: dict[str, Expr] = field(default_factory=dict)
    denominators: list[Denominator] = field(default_factory=list)
    dependent: list[str] = field(default_factory=list)
    loops: list[str] = field(default_factory=list)
    inverted: list[str] = field(default_factory=list)
    newton: list[str] = field(default_factory=list)
    causality: CausalGraph | None = None
    options: dict[str, object] = field(default_factory=dict)

    def to_text(self) -> str:
        """The equations in plain text, one line per state, with the large sub-expressions
        they repeat named once below them (``bgmodel.shared``)."""
        lines = [f"State equations of {self.name!r} ({len(self.states)} states):"]
        order = [s.symbol for s in self.states]
        shared = share_subexpressions(self.derivatives)
        lines += [
            f"  d{s.name}/dt = {to_text(d, order)}"
            for s, d in zip(self.states, shared.roots, strict=True)
        ]
        if shared.definitions:
            lines.append("where (sub-expressions the equations share):")
            lines += [f"  {name.name} = {to_text(d, order)}" for name, d in shared.definitions]
        if self.dependent:
            lines.append(
                "Derivative causality (dependent, eliminated): " + ", ".join(self.dependent)
            )
        if self.loops:
            lines.append("Algebraic loops solved through bonds: " + ", ".join(self.loops))
        if self.inverted:
            lines.append("Resistor laws inverted numerically: " + ", ".join(self.inverted))
        if self.newton:
            lines.append("Solved by Newton's method in the right-hand side: "
                         + "; ".join(self.newton))  # fmt: skip
        return "\n".join(lines)

    def to_latex(self) -> str:
        """The equations as a LaTeX ``aligned`` block, the shared sub-expressions' definitions
        after them (as ``to_text``)."""
        order = [s.symbol for s in self.states]
        shared = share_subexpressions(self.derivatives)
        rows = [
            rf"\dot{{{to_latex(s.symbol)}}} &= {to_latex(d, order)}"
            for s, d in zip(self.states, shared.roots, strict=True)
        ]
        rows += [f"{to_latex(name)} &= {to_latex(d, order)}" for name, d in shared.definitions]
        return "\\begin{aligned}\n" + " \\\\\n".join(rows) + "\n\\end{aligned}"


def input_rate_name(name: str) -> str:
    """The name of the input that is the time derivative of input ``name``."""
    return f"d{name}/dt"


def derive_equations(
    graph: BondGraph,
    *,
    keep_states: Iterable[str] = (),
    resistor_causality: Mapping[str, ResistorCausality] | None = None,
    variables: Variables = "energy",
) -> StateEquations:
    """Assign causality and derive explicit state equations for ``graph``.

    Args:
        keep_states: storage elements that must keep a state (see ``assign_causality``).
        resistor_causality: resistors whose causality is fixed (see ``assign_causality``).
        variables: ``energy`` (momenta p and displacements q as states) or ``co-energy``
            (flows f = p/I and efforts e = q/C for linear storage with a parameter value:
            states of the size of what is measured, which some solvers step better).
    """
    if variables not in ("energy", "co-energy"):
        raise BondGraphError(f"variables = {variables!r}; allowed: 'energy', 'co-energy'")
    keep = tuple(keep_states)
    fixed = dict(resistor_causality or {})
    equations = _derive(graph, keep, fixed, variables)
    equations.options = {"keep_states": keep, "resistor_causality": fixed, "variables": variables}
    return equations


def _derive(graph: BondGraph, keep: tuple[str, ...], fixed: dict[str, ResistorCausality],
            variables: Variables) -> StateEquations:  # fmt: skip
    causal = assign_causality(graph, keep_states=keep, resistor_causality=fixed)
    try:
        return _Derivation(causal, variables).run()
    except _NonlinearLoopError as loop:
        # Another causality of one of the loop's resistors may leave no nonlinear loop.
        for name in loop.resistors:
            if name in fixed:
                continue
            other = "conductance" if causal.resistors[name] == "resistance" else "resistance"
            try:
                flipped = assign_causality(graph, keep_states=keep,
                                           resistor_causality={**fixed, name: other})  # fmt: skip
                return _Derivation(flipped, variables).run()
            except (BondGraphError, _NonlinearLoopError):
                continue
        # No causality avoids it: the loop is solved by Newton inside the right-hand side.
        return _Derivation(causal, variables, newton=True).run()


class _NonlinearLoopError(Exception):
    """A nonlinear algebraic loop, with the resistors on it (whose causality could change)."""

    def __init__(self, where: str, bonds: tuple[str, ...], resistors: tuple[str, ...]) -> None:
        self.where = where
        self.bonds = bonds
        self.resistors = resistors


class _Derivation:
    def __init__(self, causal: CausalGraph, variables: Variables, newton: bool = False) -> None:
        self.causal = causal
        self.variables = variables
        self.newton = newton
        self.graph = causal.graph
        self.memo: dict[tuple[str, str], Expr] = {}
        self.visiting: set[tuple[str, str]] = set()
        self.loop_unknowns: dict[tuple[str, str], Sym] = {}
        self.loop_equations: dict[Sym, Expr] = {}
        self.accelerations: dict[str, Sym] = {}
        self.field_rates: dict[Sym, tuple[Element, Expr]] = {}  # zeta -> IR-field, its flow
        self.field_efforts: dict[str, dict[str, Expr]] = {}  # IR-field -> bond -> effort
        self.inverted: dict[str, Expr] = {}
        self.divisions: dict[Expr, tuple[tuple[str, ...], str]] = {}
        self.attached = {name: self.graph.bonds_of(name) for name in self.graph.elements}
        self.signal_values: dict[str, Expr] = {}
        self.newton_systems: list[str] = []
        self.input_rates: dict[str, str] = {}  # input -> the input of its derivative
        self.laws: dict[str, list[Expr]] = {}  # element -> what its law computes

    # -- bond variables -------------------------------------------------------------------

    def value(self, bond: Bond, var: str) -> Expr:
        """The expression of ``bond``'s effort (var ``e``) or flow (``f``)."""
        key = (bond.name, var)
        if key in self.memo:
            return self.memo[key]
        if key in self.visiting:
            unknown = self.loop_unknowns.get(key)
            if unknown is None:
                unknown = symbol(f"z_{var}{bond.name}", "unknown")
                self.loop_unknowns[key] = unknown
            return unknown
        self.visiting.add(key)
        receiver = self.causal.receiver[bond.name]
        # The effort is computed by the element that does not receive it; the flow by the one
        # that does.
        owner = bond.other(receiver) if var == "e" else receiver
        expr = self.output(self.graph.elements[owner], bond, var)
        self.visiting.discard(key)
        if key in self.loop_unknowns:
            self.loop_equations[self.loop_unknowns[key]] = expr
            expr = self.loop_unknowns[key]
        self.memo[key] = expr
        return expr

    def output(self, element: Element, bond: Bond, var: str) -> Expr:
        """What ``element`` computes for ``bond``'s variable ``var`` under its causality."""
        kind = element.kind
        if kind in ("Se", "Sf"):
            expr = self.resolve(element.value)
        elif kind == "R":
            expr = self._resistor(element, bond, var)
        elif kind in ("I", "C"):
            expr = self._storage(element, bond, var)
        elif kind == "Re":
            expr = self._reaction(element)
        elif kind == "IR":  # its causality gives it every port's flow: it computes efforts
            expr = self._field(element, bond)
        elif kind in ("TF", "MTF", "GY", "MGY"):
            expr = self._two_port(element, bond, var)
        else:
            return self._junction(element, bond, var)
        self.laws.setdefault(element.name, []).append(expr)
        return expr

    def divide(self, numerator: Expr, by: Expr, elements: tuple[str, ...], why: str) -> Expr:
        """numerator / by, remembering where each factor of ``by`` came from."""
        for factor in by.factors if isinstance(by, Mul) else (by,):
            base = factor.base if isinstance(factor, Pow) else factor
            if not isinstance(base, Const):
                self.divisions.setdefault(base, (elements, why))
        return numerator / by

    def _resistor(self, element: Element, bond: Bond, var: str) -> Expr:
        if var == "e":  # receives flow
            f = self.value(bond, "f")
            if element.value is not None:
                return self.resolve(element.value) * f
            if element.law is not None:
                return self.resolve(as_expr(element.law(f)))
            return self._inverse(element, element.inverse_law, f)
        e = self.value(bond, "e")
        if element.value is not None:
            return self.divide(e, self.resolve(element.value), (element.name,),
                               f"{element.label} in conductance causality")  # fmt: skip
        if element.inverse_law is not None:
            return self.resolve(as_expr(element.inverse_law(e)))
        return self._inverse(element, element.law, e)

    def _inverse(self, element: Element, law: object, argument: Expr) -> Expr:
        """law^-1(argument), solved numerically (see ``bgmodel.inverse``)."""
        z = symbol(f"_z_{element.name}", "unknown")
        body = self.resolve(as_expr(law(z)))  # type: ignore[operator]
        if symbols_in(body, "unknown") - {z}:
            raise BondGraphError(f"{element.label}: its law depends on an algebraic loop")
        function, others = inverse_function(element.name, body, z)
        node = apply(function, argument, *others)
        self.inverted[element.name] = node
        return node

    def _storage(self, element: Element, bond: Bond, var: str) -> Expr:
        if self.causal.storage[element.name] == "integral":
            x = self.state_symbol(element)
            if element.value is not None:
                return self.divide(x, self.resolve(element.value), (element.name,),
                                   f"the law of {element.label}")  # fmt: skip
            return self.resolve(as_expr(element.law(x)))
        if element.value is None:
            raise DerivativeCausalityError(
                f"{element.label} is in derivative causality with a nonlinear law; "
                "only linear dependent storage can be eliminated" + self._why_dependent(),
                (element.name,),
            )
        if not only_parameters(self.resolve(element.value)):
            raise DerivativeCausalityError(
                f"{element.label} is in derivative causality with a modulated value; only "
                "storage with a constant value can be eliminated",
                (element.name,),
            )
        zeta = symbol(f"d{'f' if element.kind == 'I' else 'e'}_{element.name}/dt", "unknown")
        self.accelerations[element.name] = zeta
        return element.value * zeta  # e = I df/dt, or f = C de/dt

    def _field(self, element: Element, bond: Bond) -> Expr:
        """An IR-field's effort on ``bond``: its law of every port's rate (an unknown, solved
        with the dependent storage's accelerations), flow and displacement."""
        if element.name not in self.field_efforts:
            ports = self.attached[element.name]
            flows = tuple(self.value(port, "f") for port in ports)
            rates = []
            for k, flow in enumerate(flows):  # ports of one flow (any field's) share its rate
                zeta = next((z for z, (_, f) in self.field_rates.items() if f is flow), None)
                if zeta is None:
                    zeta = symbol(f"df_{element.name}.{k}/dt", "unknown")
                    self.field_rates[zeta] = (element, flow)
                rates.append(zeta)
            moved = tuple(self.field_displacement(element, k) for k in range(len(ports))
                          if element.displacements)  # fmt: skip
            law = element.field_law
            efforts = [self.resolve(as_expr(e)) for e in law(tuple(rates), flows, moved)]  # type: ignore[misc]
            if len(efforts) != len(ports):
                raise BondGraphError(f"{element.label}: its law gives {len(efforts)} efforts "
                                     f"for its {len(ports)} ports")  # fmt: skip
            self.field_efforts[element.name] = dict(zip((p.name for p in ports), efforts,
                                                        strict=True))  # fmt: skip
        return self.field_efforts[element.name][bond.name]

    def _reaction(self, element: Element) -> Expr:
        port1, port2 = self._ports(element)
        law = element.law
        return self.resolve(as_expr(law(self.value(port1, "e"), self.value(port2, "e"))))  # type: ignore[misc]

    def _ports(self, element: Element) -> tuple[Bond, Bond]:
        port1, port2 = self.attached[element.name]
        if port1.head != element.name:
            port1, port2 = port2, port1
        return port1, port2

    def _two_port(self, element: Element, bond: Bond, var: str) -> Expr:
        port1, port2 = self._ports(element)
        m = self.resolve(element.value)
        why = (element.name,), f"{element.label} is used backwards (its modulus divides)"
        if element.kind in ("GY", "MGY"):  # e1 = g f2, e2 = g f1
            if var == "e":
                return m * self.value(port2 if bond is port1 else port1, "f")
            return self.divide(self.value(port2 if bond is port1 else port1, "e"), m, *why)
        if bond is port1:  # e1 = m e2, f1 = f2 / m
            if var == "e":
                return m * self.value(port2, "e")
            return self.divide(self.value(port2, "f"), m, *why)
        if var == "e":
            return self.divide(self.value(port1, "e"), m, *why)
        return m * self.value(port1, "f")

    def _junction(self, element: Element, bond: Bond, var: str) -> Expr:
        name = element.name
        common = "e" if element.kind == "0" else "f"
        bonds = self.attached[name]
        strong = next(b for b in bonds if self._is_strong(b, element))
        if var == common:  # a weak bond takes the junction's common variable
            return self.value(strong, var)
        sign = {b.name: 1.0 if b.head == name else -1.0 for b in bonds}
        # sum(sign_b * v_b) = 0  =>  v_s = -sign_s * sum_{b != s} sign_b v_b
        own = -sign[bond.name]
        terms = [scale(own * sign[b.name], self.value(b, var)) for b in bonds if b is not bond]
        return add(*terms)

    def _is_strong(self, bond: Bond, element: Element) -> bool:
        into = self.causal.receiver[bond.name] == element.name
        return into if element.kind == "0" else not into

    # -- signals and states ---------------------------------------------------------------

    def resolve(self, expr: Expr | None) -> Expr:
        """Replace detector signals in ``expr`` by the bond variables they measure."""
        assert expr is not None
        if not depends_on(expr, "signal"):
            return expr
        # in the order of their names, not of the set's hashes (addresses, which change from
        # run to run): the first signal resolved walks the graph first, and where that walk
        # meets an algebraic loop decides which bond's variable becomes the loop's unknown
        signals = sorted(symbols_in(expr, "signal"), key=lambda s: s.key)
        mapping: dict[Expr, Expr] = {s: self.signal(s.name) for s in signals}
        return substitute([expr], mapping)[0]

    def signal(self, name: str) -> Expr:
        if name not in self.graph.detectors:
            raise BondGraphError(f"the signal {name!r} is no detector of {self.graph.name!r}")
        if name not in self.signal_values:
            detector = self.graph.detectors[name]
            bond = self.graph.detector_bond(name)
            self.signal_values[name] = self.value(bond, "e" if detector.kind == "De" else "f")
        return self.signal_values[name]

    def field_displacement(self, element: Element, port: int) -> Sym:
        """The state q of an IR-field's port: the integral of its flow."""
        return symbol(f"q_{element.name}.{port}", "state")

    def state_symbol(self, element: Element) -> Sym:
        prefix = "p" if element.kind == "I" else "q"
        return symbol(f"{prefix}_{element.name}", "state")

    def _why_dependent(self) -> str:
        fixed = self.causal.fixed
        if not fixed:
            return ""
        labels = ", ".join(self.graph.elements[name].label for name in fixed)
        return (
            f" (the one-way law of {labels} fixes its causality, as it cannot be inverted: "
            "give it the other law too)"
        )

    # -- the whole derivation -------------------------------------------------------------

    def run(self) -> StateEquations:
        """The state equations: the states' derivatives and every other output in the graph's
        variables, then the algebraic loops and the accelerations of dependent storage and
        IR-fields solved for in all of them at once, assembled (in co-energy variables if
        asked) with what they divide by."""
        states, derivatives = self._states()
        signals = self._outputs()
        imposed = [self._imposed(name) for name in self.accelerations]
        imposed += [flow for _, flow in self.field_rates.values()]
        laws = [expr for exprs in self.laws.values() for expr in exprs]
        everything = [*derivatives, *self.memo.values(), *signals.values(), *laws, *imposed]
        everything = self._solve_unknowns(states, everything, len(imposed))
        equations = self._assemble(states, everything, list(signals))
        if self.variables == "co-energy":
            equations = _to_co_energy(equations, self.graph)
        equations.denominators = self._denominators(equations.derivatives)
        return equations

    def _states(self) -> tuple[list[StateVariable], list[Expr]]:
        """The independent states and their derivatives, in this order: integral storage (dp/dt
        = e of an I, dq/dt = f of a C), IR-fields' port displacements (dq/dt = the port's
        flow), integrators (d/dt = their signal). Deriving them first walks the graph from the
        states, which decides which bond's variable becomes an algebraic loop's unknown."""
        states: list[StateVariable] = []
        derivatives: list[Expr] = []
        for element in self.graph.storage():
            if self.causal.storage[element.name] != "integral":
                continue
            (bond,) = self.attached[element.name]
            kind = "momentum" if element.kind == "I" else "displacement"
            states.append(
                StateVariable(self.state_symbol(element).name, element.name, kind, element.initial)
            )
            derivatives.append(self.value(bond, "e" if element.kind == "I" else "f"))
        for element in self.graph.elements.values():
            if element.kind == "IR" and element.displacements:
                for k, bond in enumerate(self.attached[element.name]):
                    q = self.field_displacement(element, k)
                    states.append(StateVariable(q.name, element.name, "displacement", 0.0))
                    derivatives.append(self.value(bond, "f"))
        for name, (signal, initial) in self.graph.integrators.items():
            states.append(StateVariable(name, name, "integrator", initial))
            derivatives.append(self.resolve(signal))
        return states, derivatives

    def _outputs(self) -> dict[str, Expr]:
        """Derive every bond variable (kept in ``memo``), so that outputs and energies are
        available too; returns every detector's signal."""
        for bond in self.graph.bonds.values():
            self.value(bond, "e")
            self.value(bond, "f")
        return {name: self.signal(name) for name in self.graph.detectors}

    def _solve_unknowns(
        self, states: list[StateVariable], everything: list[Expr], imposed: int
    ) -> list[Expr]:
        """``everything`` with the algebraic loops' unknowns solved for, then (if the last
        ``imposed`` expressions, the motions imposed on dependent storage and IR-fields, are
        any) their accelerations: one substitution over the whole list, so the outputs keep
        sharing their nodes."""
        everything = self._solve_loops(everything)
        if imposed:
            solved_imposed = everything[len(everything) - imposed :]
            everything = self._eliminate_dependent(states, everything, solved_imposed)
        return everything

    def _assemble(
        self, states: list[StateVariable], everything: list[Expr], signal_names: list[str]
    ) -> StateEquations:
        """The state equations from the solved list of ``run``: the derivatives, then the bond
        variables (in ``memo``'s order), the signals and the laws (in ``laws``' order)."""
        graph = self.graph
        n, m, k = len(states), len(self.memo), len(signal_names)
        bond_values = dict(zip(self.memo, everything[n : n + m], strict=True))
        signals = dict(zip(signal_names, everything[n + m : n + m + k], strict=True))
        efforts = {b: bond_values[(b, "e")] for b in graph.bonds}
        flows = {b: bond_values[(b, "f")] for b in graph.bonds}
        return StateEquations(
            name=graph.name,
            states=states,
            derivatives=everything[:n],
            efforts=efforts,
            flows=flows,
            signals=signals,
            stored_energy=self._energies(efforts, flows),
            source_power=self._powers(("Se", "Sf"), efforts, flows),
            dissipated_power=self._powers(("R", "Re", "IR"), efforts, flows),
            parameters=dict(graph.parameters),
            inputs=self._inputs(),
            input_rates={rate: u for u, rate in self.input_rates.items()},
            laws=self._solved_laws(everything[n + m + k :]),
            storage=self._storage_variables(flows, efforts),
            dependent=sorted(self.accelerations),
            loops=sorted({bond for bond, _ in self.loop_unknowns}),
            inverted=sorted(self.inverted),
            newton=list(self.newton_systems),
            causality=self.causal,
        )

    def _solved_laws(self, solved: list[Expr]) -> dict[str, tuple[Expr, ...]]:
        """Each element's laws (what ``output`` computed for it, in order), solved: ``solved``
        begins with them in the order of ``laws``; what follows them is not theirs."""
        owners = [name for name, exprs in self.laws.items() for _ in exprs]
        laws: dict[str, tuple[Expr, ...]] = {}
        for owner, expr in zip(owners, solved[: len(owners)], strict=True):
            laws[owner] = (*laws.get(owner, ()), expr)
        return laws

    def _powers(
        self, kinds: tuple[str, ...], efforts: dict[str, Expr], flows: dict[str, Expr]
    ) -> dict[str, Expr]:
        """The power (``_power``) of each element of one of ``kinds``, in the graph's order."""
        return {
            name: self._power(name, efforts, flows)
            for name, e in self.graph.elements.items()
            if e.kind in kinds
        }

    def _inputs(self) -> dict[str, object]:
        """The input signals (sources whose value is an input) with their defaults, then the
        derivatives of inputs the dependent storage needs (None: ``simulate`` takes them from
        their input)."""
        return {
            **{
                e.name: e.default
                for e in self.graph.elements.values()
                if isinstance(e.value, Sym) and e.value.kind == "input"
            },
            **{rate: None for rate in self.input_rates.values()},
        }

    def _power(self, element: str, efforts: dict[str, Expr], flows: dict[str, Expr]) -> Expr:
        """Power into a one-port along its bond's half-arrow (out of a source); for a reaction
        resistor, in through port 1 minus out through port 2; for an IR-field, in through all
        its ports."""
        if self.graph.elements[element].kind == "IR":
            return add(*(efforts[b.name] * flows[b.name] for b in self.attached[element]))
        if self.graph.elements[element].kind == "Re":
            port1, port2 = self._ports(self.graph.elements[element])
            return efforts[port1.name] * flows[port1.name] - efforts[port2.name] * flows[port2.name]
        bond = self.attached[element][0].name
        return efforts[bond] * flows[bond]

    def _storage_variables(
        self, flows: dict[str, Expr], efforts: dict[str, Expr]
    ) -> dict[str, Expr]:
        variables: dict[str, Expr] = {}
        for element in self.graph.storage():
            (bond,) = self.attached[element.name]
            if self.causal.storage[element.name] == "integral":
                variables[element.name] = self.state_symbol(element)
            else:  # linear dependent: p = I f, q = C e
                v = flows[bond.name] if element.kind == "I" else efforts[bond.name]
                variables[element.name] = element.value * v  # type: ignore[operator]
        return variables

    def _denominators(self, derivatives: list[Expr]) -> list[Denominator]:
        """Every base the derivatives divide by, and every parameter-only one divided by
        anywhere in the derivation (a singular parameter set makes the graph ill-posed even
        where the states do not see it)."""
        result = []
        alternatives = self._alternatives()
        bases = [base for base in denominators(derivatives) if not positive(base)]
        seen = set(bases)
        bases += [d for d in self.divisions if only_parameters(d) and d not in seen]
        for base in bases:
            elements, why = self.divisions.get(
                base, ((), "a division in the elimination of loops or dependent storage")
            )
            varies = not only_parameters(base)
            if varies and self.accelerations:
                why += (
                    f"; the dependent storage {', '.join(sorted(self.accelerations))} takes its "
                    f"motion through it. {alternatives}"
                )
            result.append(Denominator(base, tuple(elements), why, varies))
        return result

    def _alternatives(self) -> str:
        kept = [e.name for e in self.graph.storage() if self.causal.storage[e.name] == "integral"]
        dependent = sorted(self.accelerations)
        return (
            f"Choose which storage keeps the state, e.g. derive_equations(..., "
            f"keep_states={dependent[:1]!r}) (states now kept by {', '.join(kept)})"
            if dependent
            else ""
        )

    def _solve_loops(self, exprs: list[Expr]) -> list[Expr]:
        if not self.loop_equations:
            return exprs
        unknowns = list(self.loop_equations)
        bonds = tuple(sorted({b for b, _ in self.loop_unknowns}))
        where = f"the algebraic loop through bonds {', '.join(bonds)}"
        try:
            solution = solve_affine([self.loop_equations[z] for z in unknowns], unknowns)
        except ZeroDivisionError:
            raise AlgebraicLoopError(f"{where} is singular", bonds) from None
        if solution is None:
            if not self.newton:
                raise _NonlinearLoopError(where, bonds, self._loop_resistors(bonds))
            residuals = [add(self.loop_equations[z], neg(z)) for z in unknowns]
            solution = implicit_solution(_system_name("loop"), residuals, unknowns,
                                         description=where)  # fmt: skip
            self.newton_systems.append(where)
        for base in denominators(solution):
            self.divisions.setdefault(base, ((), f"the solution of {where}"))
        return substitute(exprs, dict(zip(unknowns, solution, strict=True)))

    def _loop_resistors(self, bonds: tuple[str, ...]) -> tuple[str, ...]:
        """The resistors on the junctions the loop passes through."""
        graph = self.graph
        ends = {end for b in bonds for end in (graph.bonds[b].tail, graph.bonds[b].head)}
        return tuple(
            sorted(
                name
                for name, e in graph.elements.items()
                if e.kind == "R" and (name in ends or self.attached[name][0].other(name) in ends)
            )
        )

    def _imposed(self, name: str) -> Expr:
        """The flow (I) or effort (C) the graph imposes on a dependent storage element."""
        element = self.graph.elements[name]
        (bond,) = self.attached[name]
        return self.memo[(bond.name, "f" if element.kind == "I" else "e")]

    def _eliminate_dependent(
        self, states: list[StateVariable], exprs: list[Expr], imposed_all: list[Expr]
    ) -> list[Expr]:
        rated = [(self.graph.elements[name], zeta) for name, zeta in self.accelerations.items()]
        rated += [(element, zeta) for zeta, (element, _) in self.field_rates.items()]
        names = tuple(sorted({element.name for element, _ in rated}))
        what = " and ".join(kind for kind, there in (("the dependent storage", self.accelerations),
                                                      ("the IR-fields", self.field_rates)) if there)
        state_symbols = [s.symbol for s in states]
        derivatives = exprs[: len(states)]
        unknown_set = {zeta for _, zeta in rated}
        equations: list[Expr] = []
        zetas: list[Sym] = []
        for (element, zeta), imposed in zip(rated, imposed_all, strict=True):
            if symbols_in(imposed, "unknown") & unknown_set:
                raise DerivativeCausalityError(
                    f"the motion imposed on {element.label} depends on accelerations "
                    "(a higher-index problem); it cannot be eliminated" + self._why_dependent(),
                    names,
                )
            (slopes,) = jacobian([imposed], state_symbols)
            rate = [mul(slope, d) for slope, d in zip(slopes, derivatives, strict=True)]
            for u in sorted(symbols_in(imposed, "input"), key=lambda s: s.key):
                rate.append(mul(diff(imposed, u), self._input_rate(u, element)))
            equations.append(add(diff(imposed, TIME), *rate))
            zetas.append(zeta)
        try:
            solution = solve_affine(equations, zetas)
        except ZeroDivisionError:
            raise DerivativeCausalityError(
                f"{what} " + ", ".join(names) + " cannot be eliminated "
                "(the system of their accelerations is singular)" + self._why_dependent(),
                names,
            ) from None
        if solution is None:  # accelerations enter nonlinearly: Newton inside the RHS
            where = f"the accelerations of {what} {', '.join(names)}"
            residuals = [add(g, neg(z)) for g, z in zip(equations, zetas, strict=True)]
            solution = implicit_solution(_system_name("dependent"), residuals, zetas,
                                         description=where)  # fmt: skip
            self.newton_systems.append(where)
        for base in denominators(solution):
            self.divisions.setdefault(
                base, (names, f"the elimination of {what} {', '.join(names)}")
            )
        return substitute(exprs, dict(zip(zetas, solution, strict=True)))

    def _input_rate(self, u: Sym, element: Element) -> Sym:
        """The input d<u>/dt, supplied with u (see ``bgmodel.simulate``): the derivative of a
        number or of a profile with a ``derivative()`` method; a black-box u(t) is refused."""
        rate = symbol(input_rate_name(u.name), "input")
        if u.name not in self.input_rates:
            default = self.graph.elements[u.name].default
            if callable(default) and not callable(getattr(default, "derivative", None)):
                raise DerivativeCausalityError(
                    f"the motion imposed on {element.label} depends on the input {u.name!r}, "
                    "a black-box function of time whose derivative is unknown: give it as an "
                    "expression of t (bgmodel.TIME), or as an object with a derivative() method "
                    "returning its derivative" + self._why_dependent(),
                    (element.name,),
                )
            self.input_rates[u.name] = rate.name
        return rate

    def _energies(self, efforts: dict[str, Expr], flows: dict[str, Expr]) -> dict[str, Expr | None]:
        energies: dict[str, Expr | None] = {}
        for element in self.graph.storage():
            (bond,) = self.attached[element.name]
            if self.causal.storage[element.name] == "integral":
                x = self.state_symbol(element)
                if element.value is not None:  # p^2/(2 I) or q^2/(2 C)
                    value = self.resolve(element.value)
                    energies[element.name] = mul(x, x, power(value, -1)) * 0.5
                else:
                    energies[element.name] = (
                        self.resolve(as_expr(element.energy(x))) if element.energy else None
                    )
            else:  # linear dependent: I f^2/2 or C e^2/2
                v = flows[bond.name] if element.kind == "I" else efforts[bond.name]
                energies[element.name] = mul(element.value, v, v) * 0.5  # type: ignore[arg-type]
        return energies


def _to_co_energy(eq: StateEquations, graph: BondGraph) -> StateEquations:
    """The same equations with f = p/I and e = q/C as states for linear storage whose value
    depends on parameters only."""
    mapping: dict[Expr, Expr] = {}
    states: list[StateVariable] = []
    scales: list[Expr | None] = []
    for state in eq.states:
        element = graph.elements.get(state.element)
        value = element.value if element is not None and state.kind != "integrator" else None
        if value is None or not only_parameters(value):
            states.append(state)
            scales.append(None)
            continue
        prefix, kind = ("f", "flow") if element.kind == "I" else ("e", "effort")  # type: ignore[union-attr]
        new = symbol(f"{prefix}_{state.element}", "state")
        mapping[state.symbol] = value * new
        initial = state.initial
        if isinstance(initial, Expr) or initial != 0.0:
            initial = as_expr(initial) / value
        states.append(StateVariable(new.name, state.element, kind, initial))
        scales.append(value)
    if not mapping:
        return eq
    swapped = Substitution(mapping)  # one substitution for all: the outputs share their nodes
    derivatives = [
        d if scale is None else d / scale
        for d, scale in zip(swapped(eq.derivatives), scales, strict=True)
    ]

    def swap(values: dict[str, Expr]) -> dict[str, Expr]:
        return dict(zip(values, swapped(list(values.values())), strict=True))

    energies = {k: None if v is None else swapped([v])[0] for k, v in eq.stored_energy.items()}
    return StateEquations(
        name=eq.name,
        states=states,
        derivatives=derivatives,
        efforts=swap(eq.efforts),
        flows=swap(eq.flows),
        signals=swap(eq.signals),
        stored_energy=energies,
        source_power=swap(eq.source_power),
        dissipated_power=swap(eq.dissipated_power),
        parameters=eq.parameters,
        inputs=eq.inputs,
        input_rates=eq.input_rates,
        laws={k: tuple(swapped(list(v))) for k, v in eq.laws.items()},
        storage=swap(eq.storage),
        dependent=eq.dependent,
        loops=eq.loops,
        inverted=eq.inverted,
        newton=eq.newton,
        causality=eq.causality,
        options=eq.options,
    )


__all__ = ["Denominator", "StateEquations", "StateVariable", "derive_equations",
           "input_rate_name"]
