"""Stage 4 (codegen): a finished SX `casadi.Function` -> plain Python source that rebuilds it.

`SxSourcePrinter` prints one instruction per line (named work registers), so
that the generated package is readable, diffable, independent of the casadi
serialisation format and importable without sympy.  Table-driven, with one
declared place for unsupported operations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from ..symbolic.to_casadi import UnsupportedExpression

_BINARY = {ca.OP_ADD: "{0} + {1}", ca.OP_SUB: "{0} - {1}", ca.OP_MUL: "{0} * {1}", ca.OP_DIV: "{0} / {1}",
           ca.OP_POW: "ca.power({0}, {1})", ca.OP_CONSTPOW: "ca.constpow({0}, {1})",
           ca.OP_LT: "{0} < {1}", ca.OP_LE: "{0} <= {1}", ca.OP_EQ: "{0} == {1}", ca.OP_NE: "{0} != {1}",
           ca.OP_AND: "ca.logic_and({0}, {1})", ca.OP_OR: "ca.logic_or({0}, {1})",
           ca.OP_FMIN: "ca.fmin({0}, {1})", ca.OP_FMAX: "ca.fmax({0}, {1})", ca.OP_ATAN2: "ca.atan2({0}, {1})",
           ca.OP_IF_ELSE_ZERO: "ca.if_else({0}, {1}, 0)", ca.OP_COPYSIGN: "ca.copysign({0}, {1})",
           ca.OP_HYPOT: "ca.hypot({0}, {1})"}
_UNARY = {ca.OP_ASSIGN: "{0}", ca.OP_NEG: "-{0}", ca.OP_SQ: "{0} * {0}", ca.OP_SQRT: "ca.sqrt({0})",
          ca.OP_SIN: "ca.sin({0})", ca.OP_COS: "ca.cos({0})", ca.OP_TAN: "ca.tan({0})", ca.OP_EXP: "ca.exp({0})",
          ca.OP_LOG: "ca.log({0})", ca.OP_FABS: "ca.fabs({0})", ca.OP_SIGN: "ca.sign({0})",
          ca.OP_INV: "1 / {0}", ca.OP_TWICE: "2 * {0}", ca.OP_NOT: "ca.logic_not({0})",
          ca.OP_FLOOR: "ca.floor({0})", ca.OP_CEIL: "ca.ceil({0})", ca.OP_TANH: "ca.tanh({0})"}


def _const(x: float) -> str:
    if math.isnan(x):
        return "math.nan"
    if math.isinf(x):
        return "math.inf" if x > 0 else "-math.inf"
    return repr(float(x))


@dataclass(frozen=True)
class FunctionSource:
    """Python source of one Function's builder and the data to call it."""

    name: str
    builder: str  # name of the generated Python function
    input_names: tuple[str, ...]
    input_sizes: tuple[int, ...]
    output_names: tuple[str, ...]
    output_shapes: tuple[tuple[int, int], ...]
    n_instructions: int
    body: str


class SxSourcePrinter:
    """Prints an SX Function as `def _build_<name>(<inputs>) -> list[SX]` (module docstring)."""

    def source(self, f: ca.Function) -> FunctionSource:
        if not f.is_a("SXFunction"):
            raise UnsupportedExpression(f"{f.name()} is not an SX Function")
        for k in range(f.n_in()):
            if not f.sparsity_in(k).is_dense() or f.size2_in(k) != 1:
                raise UnsupportedExpression(f"{f.name()}: input {f.name_in(k)} must be a dense column")
        lines = [self._instruction(f, k) for k in range(f.n_instructions())]
        lines = [line for line in lines if line]
        outputs = [self._output(f, k) for k in range(f.n_out())]
        builder = f"_build_{f.name()}"
        args = ", ".join(f.name_in())
        header = [f"def {builder}({args}):",
                  f'    """{f.name()}: {f.n_instructions()} SX instructions (generated)."""']
        declare = [f"    out{k} = [0.0] * {f.nnz_out(k)}" for k in range(f.n_out())]
        body = "\n".join(header + declare + ["    " + line for line in lines]
                         + [f"    return [{', '.join(outputs)}]"])
        return FunctionSource(f.name(), builder, tuple(f.name_in()), tuple(f.size1_in(k) for k in range(f.n_in())),
                              tuple(f.name_out()), tuple(f.size_out(k) for k in range(f.n_out())),
                              f.n_instructions(), body)

    @staticmethod
    def _instruction(f: ca.Function, k: int) -> str:
        op = f.instruction_id(k)
        ins, outs = f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            return f"w{outs[0]} = {f.name_in(ins[0])}[{ins[1]}]"
        if op == ca.OP_OUTPUT:
            return f"out{outs[0]}[{outs[1]}] = w{ins[0]}"
        if op == ca.OP_CONST:
            return f"w{outs[0]} = ca.SX({_const(f.instruction_constant(k))})"
        args = [f"w{i}" for i in ins]
        if op in _BINARY:
            return f"w{outs[0]} = " + _BINARY[op].format(*args)
        if op in _UNARY:
            return f"w{outs[0]} = " + _UNARY[op].format(args[0])
        raise UnsupportedExpression(f"{f.name()}: SX operation {op} has no Python translation")

    @staticmethod
    def _output(f: ca.Function, k: int) -> str:
        sp_ = f.sparsity_out(k)
        pattern = f"ca.Sparsity({sp_.size1()}, {sp_.size2()}, {list(sp_.colind())}, {list(sp_.row())})"
        return f"ca.SX({pattern}, ca.vertcat(*out{k}))" if f.nnz_out(k) else f"ca.SX({sp_.size1()}, {sp_.size2()})"
