"""Explicit state equations dx/dt = f(x, u, t) derived from a causal bond graph.

Causality says, for every bond, which element computes its effort and which its flow. The
derivation asks for each state derivative (dp/dt = e of an integral I, dq/dt = f of an integral
C, d(signal integral)/dt = the signal) and recursively for every bond variable it needs, each
computed by the element that causality names. Two things need more than substitution:

- **Algebraic loops**: a bond variable that, followed through the graph, needs itself. The
  recursion detects the cycle, stands in an unknown z for the variable, and afterwards solves
  z = G(x, z) symbolically when G is affine in z (it is for linear resistors and junction
  structures); a nonlinear or singular loop is refused with AlgebraicLoopError.
- **Derivative causality**: a storage element whose flow (I) or effort (C) is imposed by the
  rest of the graph is not independent. Its output, e.g. e = I df/dt, depends on accelerations
  zeta = df/dt; with f = f(x) known, zeta = grad f . dx/dt, which is affine in zeta, and is solved
  symbolically. The dependent element keeps no state: the independent state set remains.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from bgmodel.causality import CausalGraph, assign_causality
from bgmodel.elements import Element
from bgmodel.errors import AlgebraicLoopError, BondGraphError, DerivativeCausalityError
from bgmodel.expr import (
    TIME,
    Expr,
    Sym,
    add,
    const,
    diff,
    mul,
    power,
    solve_affine,
    substitute,
    symbol,
    symbols_in,
    to_latex,
    to_text,
)
from bgmodel.graph import Bond, BondGraph


@dataclass(frozen=True)
class StateVariable:
    """One state: an I's momentum ``p_<name>``, a C's displacement ``q_<name>``, or an integrator.

    Attributes:
        name: the state's symbol name.
        element: the storage element or integrator it belongs to.
        kind: ``momentum``, ``displacement`` or ``integrator``.
        initial: default initial value.
    """

    name: str
    element: str
    kind: str
    initial: float

    @property
    def symbol(self) -> Sym:
        return symbol(self.name, "state")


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
        dissipated_power: power into each resistor.
        parameters: default values of every parameter.
        inputs: the input signals (source values supplied as functions of time) and defaults.
        dependent: storage elements in derivative causality (eliminated).
        loops: bonds whose variables formed algebraic loops (solved).
        causality: the causal graph the equations were derived from.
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
    dependent: list[str] = field(default_factory=list)
    loops: list[str] = field(default_factory=list)
    causality: CausalGraph | None = None

    def to_text(self) -> str:
        """The equations in plain text, one line per state."""
        lines = [f"State equations of {self.name!r} ({len(self.states)} states):"]
        lines += [
            f"  d{s.name}/dt = {to_text(d)}"
            for s, d in zip(self.states, self.derivatives, strict=True)
        ]
        if self.dependent:
            lines.append(
                "Derivative causality (dependent, eliminated): " + ", ".join(self.dependent)
            )
        if self.loops:
            lines.append("Algebraic loops solved through bonds: " + ", ".join(self.loops))
        return "\n".join(lines)

    def to_latex(self) -> str:
        """The equations as a LaTeX ``aligned`` block."""
        rows = [
            rf"\dot{{{to_latex(s.symbol)}}} &= {to_latex(d)}"
            for s, d in zip(self.states, self.derivatives, strict=True)
        ]
        return "\\begin{aligned}\n" + " \\\\\n".join(rows) + "\n\\end{aligned}"


def derive_equations(graph: BondGraph) -> StateEquations:
    """Assign causality and derive explicit state equations for ``graph``."""
    return _Derivation(assign_causality(graph)).run()


class _Derivation:
    def __init__(self, causal: CausalGraph) -> None:
        self.causal = causal
        self.graph = causal.graph
        self.memo: dict[tuple[str, str], Expr] = {}
        self.visiting: set[tuple[str, str]] = set()
        self.loop_unknowns: dict[tuple[str, str], Sym] = {}
        self.loop_equations: dict[Sym, Expr] = {}
        self.accelerations: dict[str, Sym] = {}
        self.attached = {name: self.graph.bonds_of(name) for name in self.graph.elements}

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
            return self.resolve(element.value)
        if kind == "R":
            return self._resistor(element, bond, var)
        if kind in ("I", "C"):
            return self._storage(element, bond, var)
        if kind in ("TF", "MTF", "GY", "MGY"):
            return self._two_port(element, bond, var)
        return self._junction(element, bond, var)

    def _resistor(self, element: Element, bond: Bond, var: str) -> Expr:
        if var == "e":  # receives flow
            f = self.value(bond, "f")
            return element.value * f if element.value is not None else element.law(f)
        e = self.value(bond, "e")
        if element.value is not None:
            return e / element.value
        if element.inverse_law is None:
            raise BondGraphError(f"{element.label} has no law f = phi(e) for its causality")
        return element.inverse_law(e)

    def _storage(self, element: Element, bond: Bond, var: str) -> Expr:
        if self.causal.storage[element.name] == "integral":
            x = self.state_symbol(element)
            if element.value is not None:
                return x / element.value
            return element.law(x)
        if element.value is None:
            raise DerivativeCausalityError(
                f"{element.label} is in derivative causality with a nonlinear law; "
                "only linear dependent storage can be eliminated",
                (element.name,),
            )
        zeta = symbol(f"d{'f' if element.kind == 'I' else 'e'}_{element.name}/dt", "unknown")
        self.accelerations[element.name] = zeta
        return element.value * zeta  # e = I df/dt, or f = C de/dt

    def _two_port(self, element: Element, bond: Bond, var: str) -> Expr:
        port1, port2 = self.attached[element.name]
        if port1.head != element.name:
            port1, port2 = port2, port1
        m = self.resolve(element.value)
        gyrator = element.kind in ("GY", "MGY")
        if gyrator:  # e1 = g f2, e2 = g f1
            if var == "e":
                return m * self.value(port2 if bond is port1 else port1, "f")
            return self.value(port2 if bond is port1 else port1, "e") / m
        if bond is port1:  # e1 = m e2, f1 = f2 / m
            return m * self.value(port2, "e") if var == "e" else self.value(port2, "f") / m
        return self.value(port1, "e") / m if var == "e" else m * self.value(port1, "f")

    def _junction(self, element: Element, bond: Bond, var: str) -> Expr:
        name = element.name
        common = "e" if element.kind == "0" else "f"
        bonds = self.attached[name]
        strong = next(b for b in bonds if self._is_strong(b, element))
        if var == common:  # a weak bond takes the junction's common variable
            return self.value(strong, var)
        sign = {b.name: 1.0 if b.head == name else -1.0 for b in bonds}
        # sum(sign_b * v_b) = 0  =>  v_s = -sign_s * sum_{b != s} sign_b v_b
        terms = [
            mul(const(-sign[bond.name] * sign[b.name]), self.value(b, var))
            for b in bonds
            if b is not bond
        ]
        return add(*terms)

    def _is_strong(self, bond: Bond, element: Element) -> bool:
        into = self.causal.receiver[bond.name] == element.name
        return into if element.kind == "0" else not into

    # -- signals and states ---------------------------------------------------------------

    def resolve(self, expr: Expr) -> Expr:
        """Replace detector signals in ``expr`` by the junction variables they measure."""
        signals = symbols_in(expr, "signal")
        if not signals:
            return expr
        mapping: dict[Expr, Expr] = {s: self.signal(s.name) for s in signals}
        return substitute([expr], mapping)[0]

    def signal(self, name: str) -> Expr:
        detector = self.graph.detectors[name]
        junction = self.graph.elements[detector.junction]
        bond = self.attached[junction.name][0]
        return self.value(bond, "e" if detector.kind == "De" else "f")

    def state_symbol(self, element: Element) -> Sym:
        prefix = "p" if element.kind == "I" else "q"
        return symbol(f"{prefix}_{element.name}", "state")

    # -- the whole derivation -------------------------------------------------------------

    def run(self) -> StateEquations:
        graph = self.graph
        states: list[StateVariable] = []
        derivatives: list[Expr] = []
        for element in graph.storage():
            if self.causal.storage[element.name] != "integral":
                continue
            (bond,) = self.attached[element.name]
            kind = "momentum" if element.kind == "I" else "displacement"
            states.append(
                StateVariable(self.state_symbol(element).name, element.name, kind, element.initial)
            )
            derivatives.append(self.value(bond, "e" if element.kind == "I" else "f"))
        for name, (signal, initial) in graph.integrators.items():
            states.append(StateVariable(name, name, "integrator", initial))
            derivatives.append(self.resolve(signal))
        # Every bond variable, so that outputs and energies are available too.
        for bond in graph.bonds.values():
            self.value(bond, "e")
            self.value(bond, "f")
        signals = {name: self.signal(name) for name in graph.detectors}

        imposed = [self._imposed(name) for name in self.accelerations]
        everything = [*derivatives, *self.memo.values(), *signals.values(), *imposed]
        everything = self._solve_loops(everything)
        if imposed:
            solved_imposed = everything[len(everything) - len(imposed) :]
            everything = self._eliminate_dependent(states, everything, solved_imposed)

        n = len(derivatives)
        derivatives = everything[:n]
        bond_values = dict(zip(self.memo, everything[n : n + len(self.memo)], strict=True))
        start = n + len(self.memo)
        signals = dict(zip(signals, everything[start : start + len(signals)], strict=True))
        efforts = {b: bond_values[(b, "e")] for b in graph.bonds}
        flows = {b: bond_values[(b, "f")] for b in graph.bonds}

        def power(element: str) -> Expr:  # a one-port's power along its bond's half-arrow
            bond = self.attached[element][0].name
            return efforts[bond] * flows[bond]

        return StateEquations(
            name=graph.name,
            states=states,
            derivatives=derivatives,
            efforts=efforts,
            flows=flows,
            signals=signals,
            stored_energy=self._energies(efforts, flows),
            source_power={
                name: power(name) for name, e in graph.elements.items() if e.kind in ("Se", "Sf")
            },
            dissipated_power={
                name: power(name) for name, e in graph.elements.items() if e.kind == "R"
            },
            parameters=dict(graph.parameters),
            inputs={
                e.name: e.default
                for e in graph.elements.values()
                if isinstance(e.value, Sym) and e.value.kind == "input"
            },
            dependent=sorted(self.accelerations),
            loops=sorted({bond for bond, _ in self.loop_unknowns}),
            causality=self.causal,
        )

    def _solve_loops(self, exprs: list[Expr]) -> list[Expr]:
        if not self.loop_equations:
            return exprs
        unknowns = list(self.loop_equations)
        bonds = tuple(sorted({b for b, _ in self.loop_unknowns}))
        try:
            solution = solve_affine([self.loop_equations[z] for z in unknowns], unknowns)
        except ZeroDivisionError:
            raise AlgebraicLoopError(
                f"the algebraic loop through bonds {', '.join(bonds)} is singular", bonds
            ) from None
        if solution is None:
            raise AlgebraicLoopError(
                f"the algebraic loop through bonds {', '.join(bonds)} is nonlinear; break it "
                "with a storage element or give the resistors the other causality",
                bonds,
            )
        return substitute(exprs, dict(zip(unknowns, solution, strict=True)))

    def _imposed(self, name: str) -> Expr:
        """The flow (I) or effort (C) the graph imposes on a dependent storage element."""
        element = self.graph.elements[name]
        (bond,) = self.attached[name]
        return self.memo[(bond.name, "f" if element.kind == "I" else "e")]

    def _eliminate_dependent(
        self, states: list[StateVariable], exprs: list[Expr], imposed_all: list[Expr]
    ) -> list[Expr]:
        names = tuple(sorted(self.accelerations))
        state_symbols = [s.symbol for s in states]
        derivatives = exprs[: len(states)]
        unknown_set = set(self.accelerations.values())
        equations: list[Expr] = []
        zetas: list[Sym] = []
        for (name, zeta), imposed in zip(self.accelerations.items(), imposed_all, strict=True):
            element = self.graph.elements[name]
            if symbols_in(imposed, "unknown") & unknown_set:
                raise DerivativeCausalityError(
                    f"the motion imposed on {element.label} depends on accelerations "
                    "(a higher-index problem); it cannot be eliminated",
                    names,
                )
            if symbols_in(imposed, "input"):
                raise DerivativeCausalityError(
                    f"the motion imposed on {element.label} depends on a time-varying input, "
                    "whose derivative is unknown",
                    names,
                )
            rate = [
                mul(diff(imposed, x), d) for x, d in zip(state_symbols, derivatives, strict=True)
            ]
            equations.append(add(diff(imposed, TIME), *rate))
            zetas.append(zeta)
        try:
            solution = solve_affine(equations, zetas)
        except ZeroDivisionError:
            solution = None
        if solution is None:
            raise DerivativeCausalityError(
                "the dependent storage elements " + ", ".join(names) + " cannot be eliminated "
                "(their accelerations enter nonlinearly or the system is singular)",
                names,
            )
        return substitute(exprs, dict(zip(zetas, solution, strict=True)))

    def _energies(self, efforts: dict[str, Expr], flows: dict[str, Expr]) -> dict[str, Expr | None]:
        energies: dict[str, Expr | None] = {}
        for element in self.graph.storage():
            (bond,) = self.attached[element.name]
            if self.causal.storage[element.name] == "integral":
                x = self.state_symbol(element)
                if element.value is not None:  # p^2/(2 I) or q^2/(2 C)
                    energies[element.name] = mul(x, x, power(element.value, -1)) * 0.5
                else:
                    energies[element.name] = element.energy(x) if element.energy else None
            else:  # linear dependent: I f^2/2 or C e^2/2
                v = flows[bond.name] if element.kind == "I" else efforts[bond.name]
                energies[element.name] = mul(element.value, v, v) * 0.5
        return energies


__all__ = ["StateEquations", "StateVariable", "derive_equations"]
