"""Stage 3 (laws): common-subexpression elimination of an SX graph that calls sub-Functions.

`casadi.cse` hashes every call node with the whole callee (and the callees it calls), so on a law
that calls the regressor, Y P or eq 34 it costs tens of milliseconds per call node whatever the
law's own size.  `eliminate` gives the same graph (the same instructions, in the same order of
first use) by value numbering the instruction list once: each (operation, operands) is built once,
each constant once, each call of a sub-Function with the same arguments once.  Graphs without
call nodes go to `casadi.cse`, which is fast on them.
"""

from __future__ import annotations

import struct

import casadi as ca

SX = ca.SX
_BINARY = frozenset(getattr(ca, op) for op in (
    "OP_ADD", "OP_SUB", "OP_MUL", "OP_DIV", "OP_POW", "OP_CONSTPOW", "OP_LT", "OP_LE", "OP_EQ", "OP_NE", "OP_AND",
    "OP_OR", "OP_FMIN", "OP_FMAX", "OP_ATAN2", "OP_IF_ELSE_ZERO", "OP_COPYSIGN", "OP_HYPOT"))


def eliminate(inputs: list[SX], outputs: list[SX]) -> list[SX]:
    """`outputs` (functions of the symbols `inputs`) with every repeated subexpression and call built once.

    MX graphs (matrix operations, the C export's identification filters) go to `casadi.cse` too."""
    if isinstance(outputs[0], ca.MX):
        return ca.cse(outputs)
    f = ca.Function("eliminate", inputs, outputs)
    if not f.find_functions(0):
        return ca.cse(outputs)
    return _ValueNumbering(f, inputs).outputs()


class _ValueNumbering:
    """One pass over `f`'s instructions; `values[k]` is the k-th distinct value (a scalar SX)."""

    def __init__(self, f: ca.Function, inputs: list[SX]):
        self.f = f
        self.values: list[SX] = []
        self._numbers: dict[tuple, int | list[int]] = {}
        self._inputs = [x.nonzeros() for x in inputs]

    def _number(self, key: tuple, make) -> int:
        found = self._numbers.get(key)
        if found is None:
            found = len(self.values)
            self.values.append(make())
            self._numbers[key] = found
        return found

    def _call(self, g: ca.Function, operands: list[int]) -> list[int]:
        key = ("call", g.name(), tuple(operands))
        found = self._numbers.get(key)
        if found is None:
            args, position = [], 0
            for j in range(g.n_in()):
                s = g.sparsity_in(j)
                nonzeros = [self.values[v] for v in operands[position:position + s.nnz()]]
                args.append(SX(s, ca.vertcat(*nonzeros)) if nonzeros else SX(s))
                position += s.nnz()
            found = []
            for y in g.call(args):
                for element in y.nonzeros():
                    found.append(len(self.values))
                    self.values.append(element)
            self._numbers[key] = found
        return found

    def outputs(self) -> list[SX]:
        f, values, numbers = self.f, self.values, self._numbers
        calls = f.instructions_sx()
        register: dict[int, int] = {}
        out = [[SX(0)] * f.nnz_out(k) for k in range(f.n_out())]
        # the SWIG methods without their Python wrappers: this loop visits every instruction
        op_of, inputs_of, outputs_of = (getattr(ca._casadi, f"Function_instruction_{what}")
                                        for what in ("id", "input", "output"))
        binary, unary = SX.binary, SX.unary
        for k in range(f.n_instructions()):
            op, ins, outs = op_of(f, k), inputs_of(f, k), outputs_of(f, k)
            if op in _BINARY:
                key = (op, register[ins[0]], register[ins[1]])
                found = numbers.get(key)
                if found is None:
                    found = numbers[key] = len(values)
                    values.append(binary(op, values[key[1]], values[key[2]]))
                register[outs[0]] = found
            elif op == ca.OP_OUTPUT:
                out[outs[0]][outs[1]] = values[register[ins[0]]]
            elif op == ca.OP_INPUT:
                i, j = ins[0], ins[1]
                register[outs[0]] = self._number(("input", i, j), lambda: self._inputs[i][j])
            elif op == ca.OP_CONST:
                c = f.instruction_constant(k)
                register[outs[0]] = self._number(("const", struct.pack("d", c)), lambda: SX(c))
            elif op == ca.OP_ASSIGN:
                register[outs[0]] = register[ins[0]]
            elif op == ca.OP_CALL:
                found = self._call(calls[k].which_function(), [register[i] for i in ins])
                for position, r in enumerate(outs):
                    if r >= 0:  # -1: an output nonzero nothing uses
                        register[r] = found[position]
            else:
                key = (op, register[ins[0]])
                found = numbers.get(key)
                if found is None:
                    found = numbers[key] = len(values)
                    values.append(unary(op, values[key[1]]))
                register[outs[0]] = found
        return [SX(f.sparsity_out(k), ca.vertcat(*out[k])) if f.nnz_out(k) else SX(f.sparsity_out(k))
                for k in range(f.n_out())]
