"""A bond graph as users build it: named elements, named bonds with a power direction,
shared parameters, flow/effort detectors and signal integrators."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

from bgmodel.elements import Element
from bgmodel.errors import BondGraphError
from bgmodel.expr import Expr, Number, Sym, as_expr, symbol, symbols_in


@dataclass(frozen=True)
class Bond:
    """A power bond; power is positive from ``tail`` to ``head`` (the half-arrow's end)."""

    name: str
    tail: str
    head: str

    def other(self, element: str) -> str:
        """The element at the other end from ``element``."""
        return self.head if element == self.tail else self.tail


@dataclass(frozen=True)
class Detector:
    """A detector (``De`` or ``Df``): a signal equal to a junction's common effort or flow."""

    name: str
    kind: str
    junction: str


def signal_symbol(name: str) -> Sym:
    """The symbol of detector ``name``'s signal."""
    return symbol(name, "signal")


class BondGraph:
    """A bond graph under construction.

    Example::

        g = BondGraph("motor")
        g.add(Se("U", 10.0), OneJunction("1_i"), I("L", 0.05), R("R", 0.5))
        g.bond("U", "1_i"); g.bond("1_i", "L"); g.bond("1_i", "R")
    """

    def __init__(self, name: str = "bond graph") -> None:
        self.name = name
        self.elements: dict[str, Element] = {}
        self.bonds: dict[str, Bond] = {}
        self.parameters: dict[str, float] = {}
        self.detectors: dict[str, Detector] = {}
        self.integrators: dict[str, tuple[Expr, float]] = {}
        self._attached: dict[str, list[Bond]] = {}

    # -- building -------------------------------------------------------------------------

    def add(self, *elements: Element) -> BondGraph:
        """Add elements; names must be unique across elements, parameters and signals."""
        for element in elements:
            self._claim_name(element.name, f"element {element.label}")
            self.elements[element.name] = element
            self._attached[element.name] = []
            if (
                element.value is not None
                and element.default is not None
                and not callable(element.default)
            ):
                self.parameters[element.name] = float(element.default)
        return self

    def param(self, name: str, value: Number) -> Sym:
        """A shared parameter (e.g. a length used by several transformers)."""
        self._claim_name(name, f"parameter {name!r}")
        self.parameters[name] = float(value)
        return symbol(name, "param")

    def bond(self, tail: str, head: str, name: str | None = None) -> Bond:
        """Connect ``tail`` -> ``head`` (power direction); bonds are numbered if unnamed."""
        for end in (tail, head):
            if end not in self.elements:
                raise BondGraphError(f"bond {tail!r} -> {head!r}: no element named {end!r}")
        if tail == head:
            raise BondGraphError(f"bond {tail!r} -> {head!r} connects an element to itself")
        name = name or str(len(self.bonds) + 1)
        if name in self.bonds:
            raise BondGraphError(f"bond name {name!r} is already used")
        bond = Bond(name, tail, head)
        self.bonds[name] = bond
        self._attached[tail].append(bond)
        self._attached[head].append(bond)
        return bond

    def detect_flow(self, name: str, junction: str) -> Sym:
        """A ``Df`` detector on a 1-junction; returns its signal for use in expressions."""
        return self._detector(name, "Df", junction, "1")

    def detect_effort(self, name: str, junction: str) -> Sym:
        """A ``De`` detector on a 0-junction; returns its signal for use in expressions."""
        return self._detector(name, "De", junction, "0")

    def integrate(self, name: str, signal: Expr, initial: float = 0.0) -> Sym:
        """A signal integrator: a state ``name`` with d(name)/dt = signal."""
        self._claim_name(name, f"integrator {name!r}")
        self.integrators[name] = (as_expr(signal), float(initial))
        return symbol(name, "state")

    def _detector(self, name: str, kind: str, junction: str, junction_kind: str) -> Sym:
        element = self.elements.get(junction)
        if element is None or element.kind != junction_kind:
            raise BondGraphError(
                f"{kind} {name!r} must sit on a {junction_kind}-junction; {junction!r} is not one"
            )
        self._claim_name(name, f"detector {name!r}")
        self.detectors[name] = Detector(name, kind, junction)
        return signal_symbol(name)

    def _claim_name(self, name: str, what: str) -> None:
        if not name:
            raise BondGraphError(f"{what} needs a non-empty name")
        taken = {*self.elements, *self.parameters, *self.detectors, *self.integrators}
        if name in taken:
            raise BondGraphError(f"{what}: the name {name!r} is already used in {self.name!r}")

    # -- queries --------------------------------------------------------------------------

    def bonds_of(self, element: str) -> list[Bond]:
        """The bonds attached to ``element``, in the order they were made."""
        return list(self._attached[element])

    def storage(self) -> Iterator[Element]:
        """The C and I elements, in insertion order."""
        return (e for e in self.elements.values() if e.kind in ("C", "I"))

    def check(self) -> None:
        """Raise BondGraphError naming the element if ports or orientations are wrong."""
        for element in self.elements.values():
            bonds = self.bonds_of(element.name)
            kind = element.info
            if kind.ports is None:
                if not bonds:
                    raise BondGraphError(f"junction {element.name!r} has no bonds")
                continue
            if len(bonds) != kind.ports:
                raise BondGraphError(
                    f"{element.label} needs {kind.ports} bond(s), has {len(bonds)}"
                )
            ins = [b for b in bonds if b.head == element.name]
            if kind.orientation == "in" and not ins:
                raise BondGraphError(f"bond {bonds[0].name} must point into {element.label}")
            if kind.orientation == "out" and ins:
                raise BondGraphError(f"bond {bonds[0].name} must point out of {element.label}")
            if kind.orientation == "through" and len(ins) != 1:
                raise BondGraphError(
                    f"{element.label} needs one bond in (port 1) and one out (port 2)"
                )
        known = {*self.parameters, *self.detectors, *self.integrators}
        for element in self.elements.values():
            if element.value is None:
                continue
            for s in symbols_in(element.value):
                if s.kind in ("param", "state") and s.name not in known | {element.name}:
                    raise BondGraphError(
                        f"{element.label} uses {s.name!r}, which is no parameter, detector "
                        f"or integrator of {self.name!r}"
                    )
