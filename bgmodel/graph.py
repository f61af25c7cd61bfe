"""A bond graph as users build it: named elements, named bonds with a power direction,
shared parameters, detectors, signal integrators, and named ports for use as a part.

Bonds are checked when they are made: a one-port takes one bond, in the direction its kind
requires (into R, C, I; out of Se, Sf), a two-port one bond in and one out. A bond between two
elements that cannot be joined directly either way (R to C, a C to a TF's first port) gets the
implied 0-junction inserted: both elements then share one effort and exchange one flow (the
direction written still says which port of a two-port is meant).

A graph can be used as a part of another: ``port(name, element)`` names where it connects,
``include(part, prefix)`` copies it in with every name prefixed (``left.L``), its ports
reachable as ``left.<port>`` in ``bond``; the result is one flat graph.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, replace

from bgmodel.elements import Element, FieldLaw, ZeroJunction
from bgmodel.errors import BondGraphError
from bgmodel.expr import Expr, Number, Sym, as_expr, substitute, symbol, symbols_in

JUNCTIONS_KINDS = {"0", "1"}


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
    """A detector: a signal equal to an effort (``De``) or a flow (``Df``).

    It reads ``bond`` if given, else the element ``at``: a junction's common variable (De on a
    0-junction, Df on a 1-junction) or a one-port's bond.
    """

    name: str
    kind: str
    at: str | None
    bond: str | None = None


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
        self.ports: dict[str, str] = {}
        self.implied: dict[str, tuple[str, str]] = {}  # inserted junction -> the two it joins
        self._attached: dict[str, list[Bond]] = {}
        self._count = 0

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
        """Connect ``tail`` -> ``head`` (power direction); names may be ports (``left.shaft``).

        Bonds are numbered if unnamed. A bond to a junction in the wrong direction for the other
        end is refused (write it the other way round). Between two other elements, when the
        bond cannot be made as written (R and C both take power in; a C on a TF's first port),
        a 0-junction is inserted and the bond from ``tail``'s side returned.
        """
        tail, head = self._resolve(tail, (tail, head)), self._resolve(head, (tail, head))
        if tail == head:
            raise BondGraphError(f"bond {tail!r} -> {head!r} connects an element to itself")
        if name is not None and name in self.bonds:
            raise BondGraphError(f"bond name {name!r} is already used")
        for end in (tail, head):
            if self._free_directions(end) == set():
                element = self.elements[end]
                raise BondGraphError(
                    f"bond {tail!r} -> {head!r}: {element.label} already has its "
                    f"{len(self._attached[end])} bond(s)"
                )
        if "out" in self._free_directions(tail) and "in" in self._free_directions(head):
            return self._make_bond(tail, head, name)
        junction_end = JUNCTIONS_KINDS & {self.elements[tail].kind, self.elements[head].kind}
        if (
            junction_end
            and "in" in self._free_directions(tail)
            and "out" in self._free_directions(head)
        ):
            raise BondGraphError(
                f"bond {tail!r} -> {head!r}: power must flow "
                f"{self._rule(tail)} and {self._rule(head)}; write bond({head!r}, {tail!r})"
            )
        return self._join(tail, head, name)

    def remove_bond(self, name: str) -> None:
        """Remove a bond; removing a bond of an inserted junction removes the junction and
        its other bond too."""
        if name not in self.bonds:
            raise BondGraphError(f"no bond named {name!r} in {self.name!r}")
        bond = self.bonds[name]
        junction = next((e for e in (bond.tail, bond.head) if e in self.implied), None)
        doomed = [b.name for b in self._attached[junction]] if junction else [name]
        readers = [d.name for d in self.detectors.values() if d.bond in doomed]
        if junction:
            readers += [d.name for d in self.detectors.values() if d.at == junction]
        if readers:
            raise BondGraphError(
                f"bond {name!r} is read by detector(s) {', '.join(readers)}; remove them first"
            )
        for b in doomed:
            gone = self.bonds.pop(b)
            self._attached[gone.tail].remove(gone)
            self._attached[gone.head].remove(gone)
        if junction:
            del self.elements[junction], self._attached[junction], self.implied[junction]

    def remove(self, *names: str) -> None:
        """Remove elements and the bonds attached to them (not ones that detectors read)."""
        for name in names:
            if name not in self.elements:
                raise BondGraphError(f"no element named {name!r} in {self.name!r}")
            readers = [d.name for d in self.detectors.values() if d.at == name]
            if readers:
                raise BondGraphError(
                    f"{self.elements[name].label} is read by detector(s) {', '.join(readers)}"
                )
            for bond in list(self._attached[name]):
                if bond.name in self.bonds:
                    self.remove_bond(bond.name)
            if name in self.elements:
                del self.elements[name], self._attached[name]
                self.parameters.pop(name, None)
                self.ports = {p: e for p, e in self.ports.items() if e != name}

    def detect_flow(self, name: str, at: str | None = None, *, bond: str | None = None) -> Sym:
        """A ``Df`` detector on a 1-junction (its common flow), a one-port (its bond) or any
        ``bond``; returns its signal for use in expressions."""
        return self._detector(name, "Df", at, bond)

    def detect_effort(self, name: str, at: str | None = None, *, bond: str | None = None) -> Sym:
        """A ``De`` detector on a 0-junction (its common effort), a one-port (its bond) or any
        ``bond``; returns its signal for use in expressions."""
        return self._detector(name, "De", at, bond)

    def integrate(self, name: str, signal: Expr, initial: float = 0.0) -> Sym:
        """A signal integrator: a state ``name`` with d(name)/dt = signal."""
        self._claim_name(name, f"integrator {name!r}")
        self.integrators[name] = (as_expr(signal), float(initial))
        return symbol(name, "state")

    def port(self, name: str, element: str) -> None:
        """Name ``element`` as a port, where this graph connects when used as a part."""
        if element not in self.elements:
            raise BondGraphError(f"port {name!r}: no element named {element!r} in {self.name!r}")
        if name in self.ports:
            raise BondGraphError(f"port {name!r} is already defined in {self.name!r}")
        self.ports[name] = element

    def include(
        self, part: BondGraph, prefix: str, *, bind: Mapping[str, Expr | Number] | None = None
    ) -> dict[str, str]:
        """Copy ``part`` into this graph, every name prefixed by ``prefix + '.'``.

        Its parameters become parameters ``prefix.name`` with the part's values, except those
        in ``bind``: name -> an expression of this graph (e.g. a shared parameter symbol) or
        a number (the prefixed parameter's value). Its ports become ports ``prefix.port`` of
        this graph. Returns the part's port names mapped to the elements they now name.
        """
        if not prefix or "." in prefix:
            raise BondGraphError(f"part prefix {prefix!r} must be a non-empty name without '.'")
        bind = dict(bind or {})
        unknown = sorted(set(bind) - set(part.parameters))
        if unknown:
            raise BondGraphError(
                f"include {part.name!r}: {unknown[0]!r} is no parameter of it; parameters are "
                + ", ".join(part.parameters)
            )
        renamed = _PartRenaming(part, prefix, bind)
        for element in part.elements.values():
            self.add(renamed.element(element))
        for pname, value in part.parameters.items():
            bound = bind.get(pname)
            if isinstance(bound, Expr):
                continue
            full = renamed.name(pname)
            if full in self.parameters:  # an element's own parameter, already added
                if bound is not None:
                    self.parameters[full] = float(bound)
                continue
            self.param(full, value if bound is None else float(bound))
        for junction, ends in part.implied.items():
            self.implied[renamed.name(junction)] = (renamed.name(ends[0]), renamed.name(ends[1]))
        for b in part.bonds.values():
            self._make_bond(renamed.name(b.tail), renamed.name(b.head), renamed.name(b.name))
        for d in part.detectors.values():
            self._claim_name(renamed.name(d.name), f"detector {d.name!r}")
            self.detectors[renamed.name(d.name)] = Detector(
                renamed.name(d.name), d.kind, d.at and renamed.name(d.at),
                d.bond and renamed.name(d.bond),
            )  # fmt: skip
        for iname, (signal, initial) in part.integrators.items():
            self.integrate(renamed.name(iname), renamed.expr(signal), initial)
        ports = {p: renamed.name(e) for p, e in part.ports.items()}
        for p, e in ports.items():
            self.port(f"{prefix}.{p}", e)
        return ports

    # -- helpers --------------------------------------------------------------------------

    def _resolve(self, name: str, bond: tuple[str, str]) -> str:
        if name in self.elements:
            return name
        if name in self.ports:
            return self.ports[name]
        raise BondGraphError(f"bond {bond[0]!r} -> {bond[1]!r}: no element or port named {name!r}")

    def _free_directions(self, name: str) -> set[str]:
        """Directions (``in``: bond into it, ``out``) in which ``name`` can take a new bond."""
        element = self.elements[name]
        info = element.info
        bonds = self._attached[name]
        if element.port_count is None:
            return {"in", "out"}
        if len(bonds) >= element.port_count:
            return set()
        if info.orientation == "through":
            taken = {"in" if b.head == name else "out" for b in bonds}
            return {"in", "out"} - taken
        return {info.orientation}

    def _rule(self, name: str) -> str:
        element = self.elements[name]
        if element.info.orientation == "in":
            return f"into {element.label}"
        if element.info.orientation == "out":
            return f"out of {element.label}"
        if element.info.orientation == "through":
            return f"through {element.label} (one bond in, one out)"
        return f"either way at {element.label}"

    def _make_bond(self, tail: str, head: str, name: str | None) -> Bond:
        if name is None:
            while True:
                self._count += 1
                name = str(self._count)
                if name not in self.bonds:
                    break
        if name in self.bonds:
            raise BondGraphError(f"bond name {name!r} is already used")
        bond = Bond(name, tail, head)
        self.bonds[name] = bond
        self._attached[tail].append(bond)
        self._attached[head].append(bond)
        return bond

    def _join(self, tail: str, head: str, name: str | None) -> Bond:
        """Join two elements through an inserted 0-junction, each bond in a direction its end
        accepts."""
        junction = f"0_{tail}_{head}"
        n = 1
        while junction in self.elements or junction in self.parameters:
            n += 1
            junction = f"0_{tail}_{head}_{n}"
        self.add(ZeroJunction(junction))
        self.implied[junction] = (tail, head)
        bonds = []
        # Keep the written direction at each end where that end allows it: power out of the
        # tail, into the head.
        for k, (end, wanted) in enumerate(((tail, "out"), (head, "in")), start=1):
            bond_name = None if name is None else f"{name}_{k}"
            direction = wanted if wanted in self._free_directions(end) else (
                "in" if wanted == "out" else "out")  # fmt: skip
            if direction == "out":
                bonds.append(self._make_bond(end, junction, bond_name))
            else:
                bonds.append(self._make_bond(junction, end, bond_name))
        return bonds[0]

    def _detector(self, name: str, kind: str, at: str | None, bond: str | None) -> Sym:
        if (at is None) == (bond is None):
            raise BondGraphError(f"{kind} {name!r}: give an element or bond=, exactly one")
        if bond is not None and bond not in self.bonds:
            raise BondGraphError(f"{kind} {name!r}: no bond named {bond!r} in {self.name!r}")
        if at is not None:
            at = self.ports.get(at, at)
            element = self.elements.get(at)
            common = "0" if kind == "De" else "1"
            if element is None or not (element.kind == common or element.port_count == 1):
                what = "effort" if kind == "De" else "flow"
                raise BondGraphError(
                    f"{kind} {name!r} must sit on a {common}-junction (its common {what}) or a "
                    f"one-port; {at!r} is neither: name a bond with bond="
                )
        self._claim_name(name, f"detector {name!r}")
        self.detectors[name] = Detector(name, kind, at, bond)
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

    def detector_bond(self, name: str) -> Bond:
        """The bond a detector reads."""
        detector = self.detectors[name]
        if detector.bond is not None:
            return self.bonds[detector.bond]
        bonds = self._attached[detector.at]  # type: ignore[index]
        if not bonds:
            raise BondGraphError(f"detector {name!r}: {detector.at!r} has no bonds")
        return bonds[0]

    def check(self) -> None:
        """Raise BondGraphError naming the element if a port lacks its bond or an expression
        uses a name the graph does not define."""
        for element in self.elements.values():
            bonds = self._attached[element.name]
            ports = element.port_count
            if ports is None:
                if not bonds:
                    raise BondGraphError(f"junction {element.name!r} has no bonds")
                continue
            if len(bonds) != ports:
                raise BondGraphError(f"{element.label} needs {ports} bond(s), has {len(bonds)}")
        known = {*self.parameters, *self.detectors, *self.integrators}
        for element in self.elements.values():
            value = element.value
            if value is None or (isinstance(value, Sym) and value.name == element.name):
                continue
            for s in symbols_in(value):
                if s.kind in ("param", "state", "signal") and s.name not in known | {element.name}:
                    raise BondGraphError(
                        f"{element.label} uses {s.name!r}, which is no parameter, detector "
                        f"or integrator of {self.name!r}"
                    )


class _PartRenaming:
    """Names and expressions of a part, as they read once included with a prefix."""

    def __init__(self, part: BondGraph, prefix: str, bind: Mapping[str, Expr | Number]) -> None:
        self.prefix = prefix
        self.bound = {name for name, value in bind.items() if isinstance(value, Expr)}
        mapping: dict[Expr, Expr] = {}
        for pname in part.parameters:
            bound = bind.get(pname)
            target = bound if isinstance(bound, Expr) else symbol(self.name(pname), "param")
            mapping[symbol(pname, "param")] = target
        for dname in part.detectors:
            mapping[signal_symbol(dname)] = signal_symbol(self.name(dname))
        for iname in part.integrators:
            mapping[symbol(iname, "state")] = symbol(self.name(iname), "state")
        for element in part.elements.values():
            if isinstance(element.value, Sym) and element.value.kind == "input":
                mapping[element.value] = symbol(self.name(element.name), "input")
        self.mapping = mapping

    def name(self, name: str) -> str:
        return f"{self.prefix}.{name}"

    def expr(self, e: Expr) -> Expr:
        return substitute([e], self.mapping)[0]

    def law(self, law: Callable[..., Expr] | None) -> Callable[..., Expr] | None:
        if law is None:
            return None
        return lambda *args: self.expr(as_expr(law(*args)))

    def field_law(self, law: FieldLaw | None) -> FieldLaw | None:
        if law is None:
            return None
        return lambda *args: [self.expr(as_expr(e)) for e in law(*args)]

    def element(self, element: Element) -> Element:
        return replace(
            element,
            name=self.name(element.name),
            value=None if element.value is None else self.expr(element.value),
            law=self.law(element.law),
            inverse_law=self.law(element.inverse_law),
            energy=self.law(element.energy),
            field_law=self.field_law(element.field_law),
            default=None if element.name in self.bound else element.default,
        )
