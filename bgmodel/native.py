"""Machine code for a compiled function's scalar flavour, through LLVM (``llvmlite``).

Solvers call an unbatched right-hand side thousands of times, and the scalar flavour's
straight-line Python costs about 0.13 µs per generated line: a large graph's 800 lines take
~110 µs a call. ``native_function`` translates that same generated source
(``Compiled.evaluate_source``), statement by statement, to LLVM IR and compiles it unoptimised
(30 ms for those 800 lines, ``benchmarks/bench_native.py``; a call then costs ~3 µs, most of it
ctypes' own: LLVM's optimiser took ten times as long to compile 3200 instructions, 130 ms, for
calls no faster). Its values are the scalar flavour's bit for bit: the same IEEE
operations in the same order, the C library's functions where Python calls them.

Where the scalar flavour raises (x/0, an overflowing power) and its caller falls back to numpy's
inf/NaN, the machine code gives that inf/NaN directly. What cannot be translated (a user's own
function, which only Python can call) gives None and the caller keeps Python; so does a machine
without llvmlite.
"""

from __future__ import annotations

import ast
import ctypes
import functools
import math
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bgmodel.codegen import Compiled, real_power
from bgmodel.expr import BUILTIN_FUNCTIONS, FUNCTIONS

Array = NDArray[np.float64]
NativeEvaluate = Callable[[float, Array, Sequence[float]], tuple[Array, float]]
"""``f(t, x, u) -> (values, total)``: the outputs (a new array) and their sum (non-finite where
any output is)."""

_COMPARISONS = {ast.Lt: "olt", ast.LtE: "ole", ast.Gt: "ogt", ast.GtE: "oge", ast.Eq: "oeq",
                ast.NotEq: "une"}  # fmt: skip
"""Python's float comparisons as LLVM's (ordered: false with a NaN, as Python; != is true)."""
_ARITHMETIC = {ast.Add: "fadd", ast.Sub: "fsub", ast.Mult: "fmul", ast.Div: "fdiv"}
_LIBM = ("sin", "cos", "tanh", "exp", "log", "sqrt", "pow", "fabs")
"""The C library's functions the machine code calls, as Python's ``math`` calls them."""


class UntranslatableError(Exception):
    """The source uses something only Python can evaluate."""


@dataclass(frozen=True)
class NativeFunction:
    """A compiled function's ``evaluate`` as machine code, for floats (one scenario)."""

    n_outputs: int
    n_states: int
    n_inputs: int
    call: Callable[..., float]
    """``call(t, x, c, u, out) -> total``, the arrays given by their addresses."""
    engine: object
    """LLVM's execution engine, which owns the code (it lives as long as this)."""

    def bind(self, prepared: Sequence[float]) -> NativeEvaluate:
        """``f(t, x, u)`` with ``prepared`` (what ``Compiled.prepare`` returned) fixed: ``x``
        holds at least ``n_states`` floats (the rest is not read), ``u`` the inputs."""
        c = np.array(prepared, dtype=float)
        x = np.empty(max(self.n_states, 1))
        u = np.empty(max(self.n_inputs, 1))
        out = np.empty(max(self.n_outputs, 1))
        addresses = (x.ctypes.data, c.ctypes.data, u.ctypes.data, out.ctypes.data)
        call, n, k = self.call, self.n_states, self.n_outputs
        x_at, c_at, u_at, out_at = addresses
        keep = (c, x, u, out, self.engine)  # the buffers and the code outlive every call

        def evaluate(t: float, y: Array, inputs: Sequence[float]) -> tuple[Array, float]:
            x[:n] = y[:n]
            for i, value in enumerate(inputs):
                u[i] = value
            total = call(t, x_at, c_at, u_at, out_at)
            return out[:k].copy(), total

        evaluate.keep = keep  # type: ignore[attr-defined]
        return evaluate


def native_function(compiled: Compiled) -> NativeFunction | None:
    """``compiled`` (scalar flavour) as machine code, or None where that is not possible: no
    llvmlite, or a function or name only Python knows."""
    llvm = _llvm()
    if llvm is None:
        return None
    try:
        ir, shape = _Translator(compiled).module()
    except UntranslatableError:
        return None
    module = llvm.parse_assembly(ir)
    module.verify()
    engine = llvm.create_mcjit_compiler(module, _target_machine())
    engine.finalize_object()
    address = engine.get_function_address("evaluate")
    pointer = ctypes.c_void_p
    prototype = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_double, pointer, pointer, pointer,
                                 pointer)  # fmt: skip
    n_outputs, n_states, n_inputs = shape
    return NativeFunction(n_outputs, n_states, n_inputs, prototype(address), engine)


@functools.cache
def _llvm() -> object | None:
    """llvmlite's binding layer, initialised for this machine (None without llvmlite)."""
    try:
        import llvmlite.binding as llvm
    except ImportError:
        return None
    llvm.initialize_native_target()
    llvm.initialize_native_asmprinter()
    return llvm


def _target_machine() -> object:
    """This machine's target, unoptimised (opt level 0) and without fused multiply-adds (no
    fast-math flags are emitted: each operation rounds as Python's does). A new one for each
    execution engine, which takes ownership of it (and frees it with itself)."""
    llvm = _llvm()
    return llvm.Target.from_default_triple().create_target_machine(opt=0)  # type: ignore[attr-defined]


def _double(value: float) -> str:
    """``value`` as an LLVM double constant, exactly (its IEEE bits in hexadecimal)."""
    bits = struct.unpack("<Q", struct.pack("<d", float(value)))[0]
    return f"0x{bits:016X}"


def _builtin_implementations() -> dict[int, str]:
    """id of each built-in function's scalar implementation -> its name (the only functions
    whose meaning the translator knows)."""
    known = {id(FUNCTIONS[name].scalar): name for name in BUILTIN_FUNCTIONS}
    known[id(real_power)] = "real_power"
    return known


class _Translator:
    """The evaluate step of a generated scalar source, as an LLVM module with one function
    ``double evaluate(double t, double* x, double* c, double* u, double* out)``."""

    def __init__(self, compiled: Compiled) -> None:
        self.namespace = compiled.namespace
        self.name = compiled.name
        self.source = compiled.evaluate_source
        self.known = _builtin_implementations()
        self.lines: list[str] = []
        self.values: dict[str, str] = {"t": "%t"}
        self.count = 0
        self.sizes = {"x": 0, "c": 0, "u": 0}

    def module(self) -> tuple[str, tuple[int, int, int]]:
        """The IR's text, and (outputs, states, inputs) counts."""
        function = ast.parse(self.source).body[0]
        if not (isinstance(function, ast.FunctionDef) and function.name == self.name):
            raise UntranslatableError("the source is not one function, the evaluate step")
        outputs = 0
        for statement in function.body:
            if isinstance(statement, ast.Assign) and isinstance(statement.targets[0], ast.Tuple):
                self._unpack(statement.targets[0], statement.value)
            elif isinstance(statement, ast.Assign) and isinstance(statement.targets[0], ast.Name):
                self.values[statement.targets[0].id] = self._value(statement.value)
            elif isinstance(statement, ast.Return) and isinstance(statement.value, ast.Tuple):
                outputs = self._store(statement.value.elts)
            else:
                raise UntranslatableError(ast.dump(statement))
        declarations = "\n".join(f"declare double @{f}(double)" for f in _LIBM if f != "pow")
        text = (f"{declarations}\ndeclare double @pow(double, double)\n\n"
                "define double @evaluate(double %t, ptr %x, ptr %c, ptr %u, ptr %out) {\n"
                "entry:\n  " + "\n  ".join(self.lines) + "\n}\n")  # fmt: skip
        return text, (outputs, self.sizes["x"], self.sizes["u"])

    def _new(self, instruction: str) -> str:
        self.count += 1
        name = f"%v{self.count}"
        self.lines.append(f"{name} = {instruction}")
        return name

    def _unpack(self, names: ast.Tuple, source: ast.expr) -> None:
        """``a, b, = x`` (or c, u): one load per name from that array."""
        if not isinstance(source, ast.Name) or source.id not in self.sizes:
            raise UntranslatableError(ast.dump(source))
        for i, element in enumerate(names.elts):
            if not isinstance(element, ast.Name):
                raise UntranslatableError(ast.dump(element))
            at = self._new(f"getelementptr double, ptr %{source.id}, i64 {i}")
            self.values[element.id] = self._new(f"load double, ptr {at}")
        self.sizes[source.id] = len(names.elts)

    def _store(self, results: list[ast.expr]) -> int:
        """Each output into ``out``; the function returns their sum, left to right."""
        total = _double(0.0)
        for i, result in enumerate(results):
            value = self._value(result)
            at = self._new(f"getelementptr double, ptr %out, i64 {i}")
            self.lines.append(f"store double {value}, ptr {at}")
            total = self._new(f"fadd double {total}, {value}")
        self.lines.append(f"ret double {total}")
        return len(results)

    def _value(self, node: ast.expr) -> str:
        """An LLVM value (a register or a constant) for ``node``, emitting what computes it."""
        if isinstance(node, ast.Name):
            if node.id not in self.values:
                raise UntranslatableError(node.id)
            return self.values[node.id]
        if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
            return _double(node.value)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            if isinstance(node.operand, ast.Constant):  # Python folds -1.0 to a constant
                return _double(-node.operand.value)  # type: ignore[operator]
            return self._new(f"fneg double {self._value(node.operand)}")
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            return self._power(node.left, node.right)
        if isinstance(node, ast.BinOp) and type(node.op) in _ARITHMETIC:
            a, b = self._value(node.left), self._value(node.right)
            return self._new(f"{_ARITHMETIC[type(node.op)]} double {a}, {b}")
        if isinstance(node, ast.IfExp):
            return self._choice(node)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            return self._call(node.func.id, node.args)
        raise UntranslatableError(ast.dump(node))

    def _exponent(self, node: ast.expr) -> float:
        value = self._value(node)
        if not value.startswith("0x"):
            raise UntranslatableError("an exponent that is not a constant")
        return struct.unpack("<d", struct.pack("<Q", int(value, 16)))[0]

    def _power(self, base_node: ast.expr, exponent_node: ast.expr) -> str:
        """``base ** n`` for an integer n as Python's float power computes it: the power of
        |base|, negated for a negative base and odd n; a zero base as the C library's pow
        (Python's own ±0, or numpy's ±inf where Python raises and its caller falls back)."""
        exponent = self._exponent(exponent_node)
        base = self._value(base_node)
        if not exponent.is_integer():
            raise UntranslatableError("a fractional power of a float (Python's is complex)")
        n = _double(exponent)
        magnitude = self._new(f"call double @fabs(double {base})")
        power = self._new(f"call double @pow(double {magnitude}, double {n})")
        if exponent % 2 == 0:
            return power
        negative = self._new(f"fcmp olt double {base}, {_double(0.0)}")
        negated = self._new(f"fneg double {power}")
        odd = self._new(f"select i1 {negative}, double {negated}, double {power}")
        zero = self._new(f"fcmp oeq double {base}, {_double(0.0)}")
        at_zero = self._new(f"call double @pow(double {base}, double {n})")
        return self._new(f"select i1 {zero}, double {at_zero}, double {odd}")

    def _choice(self, node: ast.IfExp) -> str:
        """``(a if l < r else b)``: both values are already computed names, so a select."""
        test = node.test
        if not (isinstance(test, ast.Compare) and len(test.ops) == 1
                and type(test.ops[0]) in _COMPARISONS):  # fmt: skip
            raise UntranslatableError(ast.dump(test))
        left, right = self._value(test.left), self._value(test.comparators[0])
        condition = self._new(f"fcmp {_COMPARISONS[type(test.ops[0])]} double {left}, {right}")
        chosen, otherwise = self._value(node.body), self._value(node.orelse)
        return self._new(f"select i1 {condition}, double {chosen}, double {otherwise}")

    def _call(self, name: str, args: list[ast.expr]) -> str:
        """A built-in function (identified by its implementation, not its name)."""
        which = self.known.get(id(self.namespace.get(name)))
        if which is None:
            raise UntranslatableError(f"{name}: not a built-in function")
        values = [self._value(a) for a in args]
        if which in ("sin", "cos", "tanh", "exp", "log", "sqrt"):
            return self._new(f"call double @{which}(double {values[0]})")
        if which == "abs":
            return self._new(f"call double @fabs(double {values[0]})")
        if which == "real_power":
            return self._real_power(*values)
        if which == "sign":
            return self._sign(values[0])
        if which in ("max", "min"):  # Python's max(a, b) is b if b > a else a
            a, b = values
            op = "ogt" if which == "max" else "olt"
            later = self._new(f"fcmp {op} double {b}, {a}")
            return self._new(f"select i1 {later}, double {b}, double {a}")
        raise UntranslatableError(which)

    def _real_power(self, base: str, exponent: str) -> str:
        """``real_power``: NaN for a negative base, inf for 0 to a negative power, else pow."""
        power = self._new(f"call double @pow(double {base}, double {exponent})")
        negative = self._new(f"fcmp olt double {base}, {_double(0.0)}")
        zero = self._new(f"fcmp oeq double {base}, {_double(0.0)}")
        below = self._new(f"fcmp olt double {exponent}, {_double(0.0)}")
        pole = self._new(f"and i1 {zero}, {below}")
        finite = self._new(f"select i1 {pole}, double {_double(math.inf)}, double {power}")
        return self._new(f"select i1 {negative}, double {_double(math.nan)}, double {finite}")

    def _sign(self, value: str) -> str:
        """-1, 0 or 1 by the sign of ``value`` (0 for -0.0), NaN for NaN."""
        positive = self._new(f"fcmp ogt double {value}, {_double(0.0)}")
        negative = self._new(f"fcmp olt double {value}, {_double(0.0)}")
        unordered = self._new(f"fcmp uno double {value}, {value}")
        low = self._new(f"select i1 {negative}, double {_double(-1.0)}, double {_double(0.0)}")
        signed = self._new(f"select i1 {positive}, double {_double(1.0)}, double {low}")
        return self._new(f"select i1 {unordered}, double {_double(math.nan)}, double {signed}")
