"""Stage 2 (symbolic): the SymPy regressor -> a CasADi SX Function, the input of every law.

`CasadiPrinter` is table-driven (SymPy function -> CasADi function), with one
declared place for unsupported nodes; each named intermediate of the
Newton-Euler recursion becomes one shared SX node, so the graph stays a DAG.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
import sympy as sp

from .kinematics import JointSymbols

if TYPE_CHECKING:
    from .regressor import RegressorModel


class UnsupportedExpression(TypeError):
    """A SymPy or CasADi node the printers do not translate."""


class CasadiPrinter:
    """SymPy -> CasADi SX, memoised per node so that shared sub-trees stay shared."""

    FUNCTIONS = {sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.exp: ca.exp, sp.log: ca.log,
                 sp.Abs: ca.fabs, sp.sign: ca.sign, sp.atan2: ca.atan2, sp.tanh: ca.tanh}

    def __init__(self, env: dict[sp.Symbol, ca.SX]):
        self.env = dict(env)
        self._memo: dict[sp.Expr, ca.SX] = {}

    def define(self, symbol: sp.Symbol, expr: sp.Expr) -> None:
        self.env[symbol] = self.convert(expr)

    def convert(self, expr: sp.Expr) -> ca.SX:
        if expr in self.env:
            return self.env[expr]
        found = self._memo.get(expr)
        if found is None:
            found = self._convert(expr)
            self._memo[expr] = found
        return found

    def _convert(self, expr: sp.Expr) -> ca.SX:
        if expr.is_Number:
            return ca.SX(float(expr))
        if expr.is_Add:
            return _balanced(ca.plus, [self.convert(a) for a in expr.args])
        if expr.is_Mul:
            return _balanced(ca.times, [self.convert(a) for a in expr.args])
        if expr.is_Pow:
            base, exp = expr.args
            if exp == 2:  # x**2 as one square, not a power call
                x = self.convert(base)
                return x * x
            if exp == -1:
                return 1 / self.convert(base)
            if exp == sp.Rational(1, 2):
                return ca.sqrt(self.convert(base))
            return ca.power(self.convert(base), self.convert(exp))
        fn = self.FUNCTIONS.get(type(expr))
        if fn is not None:
            return fn(*(self.convert(a) for a in expr.args))
        raise UnsupportedExpression(f"CasadiPrinter cannot translate {type(expr).__name__}: {expr}")


def _balanced(op, items: list[ca.SX]) -> ca.SX:
    while len(items) > 1:
        items = [op(items[k], items[k + 1]) if k + 1 < len(items) else items[k] for k in range(0, len(items), 2)]
    return items[0]


REGRESSOR_ARGUMENTS = ("q", "dq", "dq_ref", "ddq_ref")


@dataclass(frozen=True)
class SxColumns:
    """Columns of the SymPy regressor as one SX matrix over the symbols `inputs` (q, dq, dq_ref, ddq_ref)."""

    inputs: tuple[ca.SX, ...]
    matrix: ca.SX  # n x len(columns)

    def function(self, name: str, columns: list[int] | None = None) -> ca.Function:
        y = self.matrix if columns is None else self.matrix[:, columns]
        return ca.Function(name, list(self.inputs), [y], list(REGRESSOR_ARGUMENTS), ["Y"])

    def evaluate(self, q: np.ndarray, dq: np.ndarray, dq_ref: np.ndarray, ddq_ref: np.ndarray) -> np.ndarray:
        """The columns at N states (rows of the (N, n) arrays) as an (N, n, len(columns)) array."""
        count, (n, p) = q.shape[0], self.matrix.shape
        mapped = self.function("columns").map(count)
        y = np.array(mapped(q.T, dq.T, dq_ref.T, ddq_ref.T))  # n x (count p), state k in columns k p .. k p + p
        return y.reshape(n, count, p).transpose(1, 0, 2)


def sx_columns(symbols: JointSymbols, definitions: list[tuple[sp.Symbol, sp.Expr]],
               columns: list[list[sp.Expr]]) -> SxColumns:
    """The SymPy columns (each a list of n entries over the named `definitions`) as SX, each definition one node."""
    n = len(symbols.q)
    args = tuple(ca.SX.sym(k, n) for k in REGRESSOR_ARGUMENTS)
    env = {}
    for group, syms in zip(args, (symbols.q, symbols.dq, symbols.dq_ref, symbols.ddq_ref)):
        env.update({s: group[i] for i, s in enumerate(syms)})
    printer = CasadiPrinter(env)
    for symbol, expr in definitions:
        printer.define(symbol, expr)
    y = ca.SX.zeros(n, len(columns))
    for c, col in enumerate(columns):
        for k in range(n):
            y[k, c] = printer.convert(col[k])
    return SxColumns(args, y)


def regressor_function(model: RegressorModel) -> ca.Function:
    """Y over the base parameters as an SX Function (q, dq, dq_ref, ddq_ref) -> Y."""
    if model.raw_sx is not None:  # the raw columns' SX, converted once for the base-parameter search
        return model.raw_sx.function("regressor", list(model.base.independent))
    return sx_columns(model.symbols, model.definitions, model.base_columns()).function("regressor")
