"""The element library: what each bond-graph element is, as data.

Every element is an ``Element`` record: a name, a ``kind`` (a key of ``KINDS``), and the
expressions of its constitutive relation. ``KINDS`` says, per kind, how many bonds it takes and
which way its power bonds must point (the graph checks bonds against it as they are made).

Power conventions (Karnopp, Margolis & Rosenberg): bonds point *into* R, C and I elements and
*out of* sources. A two-port (TF, GY, MTF, MGY, Re) has one bond in (port 1) and one bond out
(port 2); TF: e1 = m*e2, f2 = m*f1; GY: e1 = g*f2, e2 = g*f1; Re: f1 = f2 = v(e1, e2).
Junction signs: a bond pointing into a junction counts +, out of it -.

An IR-field (``IR``) is a multiport whose bonds all point into it: its efforts are a law of
its ports' flow derivatives, flows and (optionally) the flows' integrals, the displacements,
e.g. a contact whose force resists the acceleration it causes (``IR``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

from bgmodel.expr import Expr, Number, as_expr, exp, symbol

Law = Callable[..., Expr]
FieldLaw = Callable[
    [tuple[Expr, ...], tuple[Expr, ...], tuple[Expr, ...]], Sequence[Expr | Number]
]
"""An IR-field's law: (flow derivatives, flows, displacements) -> efforts, one per port."""
Orientation = Literal["in", "out", "through", "any"]


@dataclass(frozen=True)
class Kind:
    """One element kind of the library.

    Attributes:
        symbol: the kind's bond-graph symbol (``Se``, ``R``, ``TF``, ``0``...).
        description: one line for documentation and drawings.
        ports: number of power bonds (None: any number >= 1 for junctions, an IR-field's own
            number).
        orientation: ``in`` (bond points at the element), ``out``, ``through`` (one in, one
            out) or ``any``.
    """

    symbol: str
    description: str
    ports: int | None
    orientation: Orientation


KINDS: dict[str, Kind] = {
    k.symbol: k
    for k in (
        Kind("Se", "effort source: imposes e", 1, "out"),
        Kind("Sf", "flow source: imposes f", 1, "out"),
        Kind("R", "resistor: e = R(f) or f = R^-1(e), dissipates e*f", 1, "in"),
        Kind("C", "capacitor: e = phi(q), dq/dt = f", 1, "in"),
        Kind("I", "inertia: f = phi(p), dp/dt = e", 1, "in"),
        Kind("TF", "transformer: e1 = m e2, f2 = m f1", 2, "through"),
        Kind("MTF", "modulated transformer (m a signal)", 2, "through"),
        Kind("GY", "gyrator: e1 = g f2, e2 = g f1", 2, "through"),
        Kind("MGY", "modulated gyrator (g a signal)", 2, "through"),
        Kind("Re", "reaction resistor: f1 = f2 = v(e1, e2)", 2, "through"),
        Kind("IR", "IR-field: efforts e = phi(df/dt, f, q) of its ports' flows", None, "in"),
        Kind("0", "0-junction: common effort, flows sum to zero", None, "any"),
        Kind("1", "1-junction: common flow, efforts sum to zero", None, "any"),
    )
}


@dataclass(frozen=True, eq=False)
class Element:
    """A bond-graph element.

    Attributes:
        name: unique within its graph; also the name of its parameter symbol.
        kind: a key of ``KINDS``.
        value: the source value, linear parameter (R, C, I) or modulus (TF, GY, MTF, MGY);
            None for junctions and nonlinear elements.
        law: a nonlinear constitutive law (R: effort of flow; C: effort of displacement;
            I: flow of momentum; Re: reaction flow of the two efforts), or None for linear
            elements. Laws may read detector signals (a modulated resistor).
        inverse_law: for R, flow of effort (lets the R accept either causality).
        energy: for a nonlinear C or I, stored energy as a function of its state.
        initial: initial state of a C (displacement) or I (momentum).
        default: the number behind the element's own parameter symbol, or a source's default
            input function u(t); None otherwise.
        field_law: an IR-field's law (``FieldLaw``), None for other elements.
        ports: an IR-field's number of ports (None: the kind's).
        displacements: whether an IR-field's law reads its ports' displacements (each a state
            q = integral of the port's flow).
    """

    name: str
    kind: str
    value: Expr | None = None
    law: Law | None = None
    inverse_law: Law | None = None
    energy: Law | None = None
    initial: float = 0.0
    default: float | Callable[[float], float] | None = None
    field_law: FieldLaw | None = None
    ports: int | None = None
    displacements: bool = False

    @property
    def info(self) -> Kind:
        return KINDS[self.kind]

    @property
    def port_count(self) -> int | None:
        """How many bonds the element takes (None: any number >= 1, a junction)."""
        return self.ports if self.ports is not None else self.info.ports

    @property
    def label(self) -> str:
        """``kind:name`` as drawn, e.g. ``I:L1`` (``TF_r1`` reads ``TF:r1``, a part's
        ``left.TF_r`` reads ``TF:left.r``); junctions: name."""
        if self.kind in ("0", "1"):
            return self.name
        part, dot, own = self.name.rpartition(".")
        return f"{self.kind}:{part}{dot}{own.removeprefix(self.kind + '_')}"


class Input:
    """Marks a source value that is supplied at simulation time (``inputs={name: u(t)}``)."""

    def __init__(self, default: Callable[[float], float] | None = None) -> None:
        self.default = default


SourceValue = Number | Expr | Callable[[float], float] | Input


def _parameter(name: str, value: Number | Expr, what: str) -> tuple[Expr, float | None]:
    """A numeric value becomes the parameter symbol ``name`` (with that default value)."""
    if isinstance(value, Expr):
        return value, None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{what} {name!r}: value must be a number or an expression, got {value!r}")
    return symbol(name, "param"), float(value)


def _source(kind: str, name: str, value: SourceValue) -> Element:
    if isinstance(value, Input):
        return Element(name, kind, symbol(name, "input"), default=value.default)
    if callable(value) and not isinstance(value, Expr):
        return Element(name, kind, symbol(name, "input"), default=value)
    expr, default = _parameter(name, value, kind)
    return Element(name, kind, expr, default=default)


def Se(name: str, effort: SourceValue) -> Element:
    """Effort source: a number (a parameter), an expression, a function u(t), or ``Input()``."""
    return _source("Se", name, effort)


def Sf(name: str, flow: SourceValue) -> Element:
    """Flow source: a number (a parameter), an expression, a function u(t), or ``Input()``."""
    return _source("Sf", name, flow)


def R(
    name: str,
    resistance: Number | Expr | None = None,
    *,
    effort_of_flow: Law | None = None,
    flow_of_effort: Law | None = None,
) -> Element:
    """Resistor: linear ``e = R f`` with ``resistance``, or nonlinear laws (one or both)."""
    if resistance is not None:
        if effort_of_flow or flow_of_effort:
            raise TypeError(f"R {name!r}: give either a resistance or laws, not both")
        expr, default = _parameter(name, resistance, "R")
        return Element(name, "R", expr, default=default)
    if effort_of_flow is None and flow_of_effort is None:
        raise TypeError(f"R {name!r}: give a resistance or a law")
    return Element(name, "R", law=effort_of_flow, inverse_law=flow_of_effort)


def C(
    name: str,
    capacitance: Number | Expr | None = None,
    *,
    law: Law | None = None,
    energy: Law | None = None,
    initial: float = 0.0,
) -> Element:
    """Capacitor: linear ``e = q / C``, or ``law(q) -> e``; ``initial`` is q(0)."""
    if (capacitance is None) == (law is None):
        raise TypeError(f"C {name!r}: give exactly one of capacitance or law")
    expr, default = (None, None) if capacitance is None else _parameter(name, capacitance, "C")
    return Element(name, "C", expr, law=law, energy=energy, initial=initial, default=default)


def I(  # noqa: E743 - the bond-graph name of the element
    name: str,
    inertance: Number | Expr | None = None,
    *,
    law: Law | None = None,
    energy: Law | None = None,
    initial: float = 0.0,
) -> Element:
    """Inertia: linear ``f = p / I``, or ``law(p) -> f``; ``initial`` is p(0)."""
    if (inertance is None) == (law is None):
        raise TypeError(f"I {name!r}: give exactly one of inertance or law")
    expr, default = (None, None) if inertance is None else _parameter(name, inertance, "I")
    return Element(name, "I", expr, law=law, energy=energy, initial=initial, default=default)


def TF(name: str, modulus: Number | Expr) -> Element:
    """Transformer with constant modulus m: e1 = m e2, f2 = m f1."""
    expr, default = _parameter(name, modulus, "TF")
    return Element(name, "TF", expr, default=default)


def GY(name: str, modulus: Number | Expr) -> Element:
    """Gyrator with constant modulus g: e1 = g f2, e2 = g f1."""
    expr, default = _parameter(name, modulus, "GY")
    return Element(name, "GY", expr, default=default)


def MTF(name: str, modulus: Expr) -> Element:
    """Modulated transformer: the modulus is an expression of states (e.g. cos(theta))."""
    return Element(name, "MTF", as_expr(modulus))


def MGY(name: str, modulus: Expr) -> Element:
    """Modulated gyrator: the modulus is an expression of states."""
    return Element(name, "MGY", as_expr(modulus))


def Re(
    name: str,
    rate_constant: Number | Expr | None = None,
    *,
    RT: Number | Expr = 1.0,
    law: Callable[[Expr, Expr], Expr] | None = None,
) -> Element:
    """Reaction resistor (a two-port for chemistry-like models): both ports receive effort,
    e1 the affinity of the forward side (port 1, bond in) and e2 of the reverse side (port 2,
    bond out), and carry one reaction flow v = f1 = f2.

    Mass action (default): v = kappa (exp(e1/RT) - exp(e2/RT)) with kappa = ``rate_constant``
    (a number becomes the parameter ``name``); or any ``law(e1, e2) -> v``. The law should have
    the sign of e1 - e2, so the reaction dissipates (e1 - e2) v >= 0.
    """
    if (rate_constant is None) == (law is None):
        raise TypeError(f"Re {name!r}: give exactly one of rate_constant or law")
    if law is not None:
        return Element(name, "Re", law=law)
    expr, default = _parameter(name, rate_constant, "Re")
    rt = as_expr(RT)
    return Element(
        name, "Re", expr, law=lambda e1, e2: expr * (exp(e1 / rt) - exp(e2 / rt)), default=default
    )


def IR(name: str, ports: int, law: FieldLaw, *, displacements: bool = False) -> Element:
    """IR-field: an n-port whose efforts are a law of its ports' motion,
    ``law(rates, flows, displacements) -> efforts``, each a tuple in the order its bonds were
    made (the bonds all point into it: e f is the power it takes). ``rates`` are the flows'
    time derivatives, ``displacements`` their integrals (states ``q_<name>.<k>``, from 0;
    an empty tuple unless ``displacements``). The law may read detector signals.

    An inertia and a resistor on one port are ``e = m df/dt + c f``; a contact whose friction
    projects ``m df/dt + c f`` onto a cone is not such a sum. The rates make the field take the
    flows of all its ports from the graph (derivative causality), and the accelerations of the
    graph then solve an algebraic system through its law (Newton inside the right-hand side
    where the law is not affine in them).
    """
    if isinstance(ports, bool) or not isinstance(ports, int) or ports < 1:
        raise TypeError(f"IR {name!r}: ports must be a positive integer, got {ports!r}")
    if not callable(law):
        raise TypeError(f"IR {name!r}: law must be a function (rates, flows, displacements)")
    return Element(name, "IR", field_law=law, ports=ports, displacements=displacements)


def ZeroJunction(name: str) -> Element:
    """0-junction: all bonds share one effort; signed flows sum to zero."""
    return Element(name, "0")


def OneJunction(name: str) -> Element:
    """1-junction: all bonds share one flow; signed efforts sum to zero."""
    return Element(name, "1")
