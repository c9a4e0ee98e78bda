"""Stage 4 (codegen): finished SX `casadi.Function`s -> plain Python source that rebuilds them.

`SxSourcePrinter` prints one operation per line, each temporary named and
assigned once, so that the generated package is readable, diffable,
independent of the casadi serialisation format and importable without sympy;
a value used only once is written into its user instead (`sub(mul(a, b), c)`,
loops.py): the Panda's functions.py, which Python compiles at import, went from 11,465 to 4,274 lines.
What only moves data takes no line of its own: an input nonzero is used as
`<input>[k]`, a call's output as `call<k>[j][nz]`, and the outputs are gathered
in the `return` (runs of consecutive nonzeros as slices, `*z[3:60]`).
Table-driven, with one declared place for unsupported operations.

A call of a shared sub-Function (laws/context.py) is printed as a call,
`fns["<robot>_torque"].call([...])`, and each sub-Function is printed once,
before its callers.  A derivative that CasADi's AD created for a call
(`fwd<k>_<g>`, `adj<k>_<g>`) is not printed: the package derives it again at
load time (`<g>.forward(k)`), and `package` checks now that this gives the
same name and sparsity.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import casadi as ca

from ..symbolic.to_casadi import UnsupportedExpression
from ..toolchain import map_halves
from .loops import LOOP_NAMES, Call, Const, Op, Statement, Token, render

# CasADi SX operation -> the helper of the generated module that applies it (OPERATIONS defines them)
_BINARY_NAMES = {"OP_ADD": "add", "OP_SUB": "sub", "OP_MUL": "mul", "OP_DIV": "div", "OP_POW": "power",
                 "OP_CONSTPOW": "constpow", "OP_LT": "lt", "OP_LE": "le", "OP_EQ": "eq", "OP_NE": "ne",
                 "OP_AND": "logic_and", "OP_OR": "logic_or", "OP_FMIN": "fmin", "OP_FMAX": "fmax",
                 "OP_ATAN2": "atan2", "OP_IF_ELSE_ZERO": "if_else_zero", "OP_COPYSIGN": "copysign",
                 "OP_HYPOT": "hypot"}
_UNARY_NAMES = {"OP_NEG": "neg", "OP_SQ": "sq", "OP_SQRT": "sqrt", "OP_SIN": "sin", "OP_COS": "cos",
                "OP_TAN": "tan", "OP_EXP": "exp", "OP_LOG": "log", "OP_FABS": "fabs", "OP_SIGN": "sign",
                "OP_INV": "inv", "OP_TWICE": "twice", "OP_NOT": "logic_not", "OP_FLOOR": "floor",
                "OP_CEIL": "ceil", "OP_TANH": "tanh"}
_BINARY = {getattr(ca, op): name for op, name in _BINARY_NAMES.items()}
_UNARY = {getattr(ca, op): name for op, name in _UNARY_NAMES.items()}
# `w = mul(a, b)` is `casadi.SX.binary(OP_MUL, a, b)`: the same node as `a * b`, built about ten
# times faster (the operators resolve overloads for float, DM and SX on every call)
OPERATIONS = tuple([f"{name} = partial(ca.SX.binary, ca.{op})" for op, name in _BINARY_NAMES.items()]
                   + [f"{name} = partial(ca.SX.unary, ca.{op})" for op, name in _UNARY_NAMES.items()])
# AD-created callees: prefix -> the Function method that derives them again at load
_DERIVATIVES = {"fwd": "forward", "adj": "reverse"}
_DERIVED_NAME = re.compile(r"^(fwd|adj)(\d+)_(.+)$")
SUB_FUNCTIONS = "fns"  # the builders' first argument: the sub-Functions built so far, by name


def _const(x: float) -> str:
    if math.isnan(x):
        return "math.nan"
    if math.isinf(x):
        return "math.inf" if x > 0 else "-math.inf"
    return repr(float(x))


def _sparsity(s: ca.Sparsity) -> str:
    if s.is_dense():  # most outputs: no row list to print (and to compile)
        return f"ca.Sparsity.dense({s.size1()}, {s.size2()})"
    return f"ca.Sparsity({s.size1()}, {s.size2()}, {list(s.colind())}, {list(s.row())})"


@dataclass(frozen=True)
class FunctionSource:
    """Python source of one Function's builder and the data to call it."""

    name: str
    builder: str  # name of the generated Python function
    input_names: tuple[str, ...]
    input_sizes: tuple[int, ...]
    output_names: tuple[str, ...]
    output_shapes: tuple[tuple[int, int], ...]
    n_instructions: int  # a call of a sub-Function counts as one
    body: str
    shared: bool = False  # called by other Functions: `never_inline` in the package's light form
    callees: tuple[str, ...] = ()  # the sub-Functions it calls: built before it


@dataclass(frozen=True)
class DerivedSource:
    """A sub-Function CasADi's AD made for a call: rebuilt at load as `<parent>.<method>(<order>)`."""

    name: str
    parent: str
    method: str
    order: int


@dataclass(frozen=True)
class PackageSource:
    """Every Function to rebuild, callees before callers, and which of them the package returns."""

    steps: tuple[FunctionSource | DerivedSource, ...]
    public: tuple[str, ...]

    @property
    def functions(self) -> list[FunctionSource]:
        """The public Functions' sources, in the order given to `SxSourcePrinter.package`."""
        built = {s.name: s for s in self.steps if isinstance(s, FunctionSource)}
        return [built[name] for name in self.public]


_INDEXED = re.compile(r"^(.*)\[(\d+)\]$")
_WIDTH = 116


def _items(texts: list[str]) -> list[str]:
    """Runs of consecutive nonzeros of one list, `a[3], a[4], ..., a[9]`, as one slice `*a[3:10]`."""
    out, k = [], 0
    while k < len(texts):
        m = _INDEXED.match(texts[k])
        stop = k + 1
        if m:
            stem, start = m.group(1), int(m.group(2))
            while stop < len(texts) and texts[stop] == f"{stem}[{start + stop - k}]":
                stop += 1
        if stop - k >= 3:
            out.append(f"*{m.group(1)}[{start}:{start + stop - k}]")
        else:
            out.extend(texts[k:stop])
        k = stop
    return out


def _wrapped(head: str, items: list[str], tail: str, indent: str) -> list[str]:
    """`head item, item, ... tail` over as many lines of at most _WIDTH characters as it takes."""
    lines, line = [], head
    for k, item in enumerate(items):
        piece = item + (", " if k + 1 < len(items) else "")
        if len(line) + len(piece) > _WIDTH and line.strip():
            lines.append(line.rstrip())
            line = indent
        line += piece
    lines.append(line + tail)
    return lines


class SxSourcePrinter:
    """Prints SX Functions as `def _build_<name>(fns, <inputs>) -> list[SX]` (module docstring).

    Each input arrives as the list of its nonzeros (scalar SX); `fns` holds the sub-Functions.
    """

    def package(self, functions: dict[str, ca.Function], two_processes: bool = False) -> PackageSource:
        """The public `functions` and every sub-Function they call, in build order; with `two_processes`
        the sources are printed on two processes (`toolchain.map_halves`, dealt by instruction count)."""
        self._known: dict[str, ca.Function] = {}
        for f in functions.values():
            self._known[f.name()] = f
            self._known.update((g.name(), g) for g in f.find_functions())
        self._steps: dict[str, tuple[ca.Function, bool] | DerivedSource] = {}
        callees = {g.name() for f in functions.values() for g in f.find_functions()}
        for f in functions.values():
            self._visit(f, f.name() in callees)
        printed = [step for step in self._steps.values() if isinstance(step, tuple)]
        if two_processes:
            sources = map_halves(self._source_of, printed, lambda step: step[0].n_instructions(),
                                 "printing the package's Python source")
        else:
            sources = [self._source_of(step) for step in printed]
        by_name = {s.name: s for s in sources}
        steps = tuple(step if isinstance(step, DerivedSource) else by_name[step[0].name()]
                      for step in self._steps.values())
        return PackageSource(steps, tuple(f.name() for f in functions.values()))

    def _source_of(self, step: tuple[ca.Function, bool]) -> FunctionSource:
        return self.source(*step)

    def _visit(self, f: ca.Function, shared: bool) -> None:
        if f.name() in self._steps:
            return
        derived = _DERIVED_NAME.match(f.name()) if shared else None
        if derived:
            prefix, order, parent = derived.groups()
            self._visit(self._resolve(parent, f.name()), True)
            self._check_derivation(self._resolve(parent, f.name()), _DERIVATIVES[prefix], int(order), f)
            self._steps[f.name()] = DerivedSource(f.name(), parent, _DERIVATIVES[prefix], int(order))
            return
        for g in f.find_functions(0):
            self._visit(g, True)
        self._steps[f.name()] = (f, shared)  # printed once the order is known (`package`)

    def _resolve(self, name: str, called: str) -> ca.Function:
        """The Function `name`: one of the package's, or a derivative of one that no law calls directly."""
        if name not in self._known:
            derived = _DERIVED_NAME.match(name)
            if not derived:
                raise UnsupportedExpression(f"the laws call {called}, a derivative of {name}, which is neither "
                                            "a Function of the package nor a derivative of one")
            prefix, order, parent = derived.groups()
            self._known[name] = getattr(self._resolve(parent, called), _DERIVATIVES[prefix])(int(order))
        return self._known[name]

    @staticmethod
    def _check_derivation(parent: ca.Function, method: str, order: int, called: ca.Function) -> None:
        """What the package derives at load must be the Function the laws call: same name and sparsity."""
        again = getattr(parent, method)(order)
        same = (again.name() == called.name() and again.n_in() == called.n_in() and again.n_out() == called.n_out()
                and all(again.sparsity_in(k) == called.sparsity_in(k) for k in range(again.n_in()))
                and all(again.sparsity_out(k) == called.sparsity_out(k) for k in range(again.n_out())))
        if not same:
            raise UnsupportedExpression(f"{parent.name()}.{method}({order}) is not the {called.name()} "
                                        "that the laws call; it cannot be derived again at load")

    def source(self, f: ca.Function, shared: bool = False) -> FunctionSource:
        if not f.is_a("SXFunction"):
            raise UnsupportedExpression(f"{f.name()} is not an SX Function")
        for k in range(f.n_in()):
            if not f.sparsity_in(k).is_dense() or f.size2_in(k) != 1:
                raise UnsupportedExpression(f"{f.name()}: input {f.name_in(k)} must be a dense column")
        instructions = f.instructions_sx() if f.find_functions(0) else None  # only call nodes need it
        registers: dict[int, Token] = {}
        statements: list[Statement] = []
        outputs: list[list[Token | None]] = [[None] * f.nnz_out(k) for k in range(f.n_out())]
        for k in range(f.n_instructions()):
            self._instruction(f, k, registers, statements, instructions, outputs)
        clash = set(f.name_in()) & set(LOOP_NAMES)
        if clash:
            raise UnsupportedExpression(f"{f.name()}: input names {sorted(clash)} are the printer's loop names")
        lines, outputs = render(statements, outputs, _items, _wrapped)
        builder = f"_build_{f.name()}"
        args = ", ".join([SUB_FUNCTIONS, *f.name_in()])
        header = [f"def {builder}({args}):",
                  f'    """{f.name()}: {f.n_instructions()} SX instructions (generated)."""']
        returned = ["    return ["]
        for k in range(f.n_out()):
            returned += self._output(f, k, outputs[k])
        body = "\n".join(header + ["    " + line for line in lines] + returned + ["    ]"])
        return FunctionSource(f.name(), builder, tuple(f.name_in()), tuple(f.size1_in(k) for k in range(f.n_in())),
                              tuple(f.name_out()), tuple(f.size_out(k) for k in range(f.n_out())),
                              f.n_instructions(), body, shared, tuple(sorted(g.name() for g in f.find_functions(0))))

    def _instruction(self, f: ca.Function, k: int, registers: dict[int, Token], statements: list[Statement],
                     instructions, outputs: list[list[Token | None]]) -> None:
        op = f.instruction_id(k)
        ins, outs = f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            registers[outs[0]] = ("x", f.name_in(ins[0]), ins[1])
        elif op == ca.OP_OUTPUT:
            outputs[outs[0]][outs[1]] = registers[ins[0]]
        elif op == ca.OP_ASSIGN:
            registers[outs[0]] = registers[ins[0]]
        elif op == ca.OP_CALL:
            self._call(k, instructions[k].which_function(), ins, outs, registers, statements)
        else:
            if op == ca.OP_CONST:
                statements.append(Const(_const(f.instruction_constant(k))))
            elif op in _BINARY:
                statements.append(Op(_BINARY[op], [registers[ins[0]], registers[ins[1]]]))
            elif op in _UNARY:
                statements.append(Op(_UNARY[op], [registers[ins[0]]]))
            else:
                raise UnsupportedExpression(f"{f.name()}: SX operation {op} has no Python translation")
            registers[outs[0]] = ("t", len(statements) - 1)

    @staticmethod
    def _call(k: int, g: ca.Function, ins: list[int], outs: list[int], registers: dict[int, Token],
              statements: list[Statement]) -> None:
        """One call node: the callee's inputs from their nonzeros; each used output nonzero is `call<k>[j][nz]`."""
        result = f"call{k}"
        args, position = [], 0
        for j in range(g.n_in()):
            s = g.sparsity_in(j)
            tokens = [registers[i] for i in ins[position:position + s.nnz()]]
            position += s.nnz()
            if s.nnz() == 0:
                args.append((f"    ca.SX({s.size1()}, {s.size2()})", [], ","))
            elif s.is_dense() and s.size2() == 1:
                args.append(("    ca.vertcat(", tokens, "),"))
            elif s.is_dense():
                args.append(("    ca.reshape(ca.vertcat(", tokens, f"), {s.size1()}, {s.size2()}),"))
            else:
                args.append((f"    ca.SX({_sparsity(s)}, ca.vertcat(", tokens, ")),"))
        statements.append(Call(f'{result} = [y.nonzeros() for y in {SUB_FUNCTIONS}["{g.name()}"].call([', args))
        position = 0
        for j in range(g.n_out()):
            for nz in range(g.nnz_out(j)):
                if outs[position] >= 0:  # -1: this output nonzero is not used
                    registers[outs[position]] = ("x", f"{result}[{j}]", nz)
                position += 1

    @staticmethod
    def _output(f: ca.Function, k: int, nonzeros: list[str]) -> list[str]:
        s = f.sparsity_out(k)
        if not f.nnz_out(k):
            return [f"        ca.SX({s.size1()}, {s.size2()}),"]
        return _wrapped(f"        ca.SX({_sparsity(s)}, ca.vertcat(", _items(nonzeros), ")),", "            ")
