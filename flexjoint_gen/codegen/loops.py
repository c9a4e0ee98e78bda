"""Stage 4 (codegen): one builder's statements -> Python lines, repeated blocks printed as `for` loops.

An SX graph of a law that works entry by entry (a filter over the n r entries of a regressor, a
projection over the r estimates) lists, in CasADi's order, the same few operations once per entry:

    w0 = mul(lam[0], call17[0][0])          for k in range(399):
    w1 = sub(w0, call17[1][0])                  u0 = mul(lam[0], call17[0][k])
    ...                               ->        u1 = sub(u0, call17[1][k])
    w6 = mul(lam[0], call17[0][1])              ...
    w7 = sub(w6, call17[1][1])                  v1_5.append(u5)

`render` finds such blocks (greedily, left to right) and prints each once in a loop: the operations
run in the same order as the straight-line form, so the rebuilt graph is the same.  A block qualifies
when, in every repetition k, each operand is a value of the same repetition at the same place
(`u<m>`), one value from before the block (the same in every repetition), or the nonzero
`a + b k` of an input, a call's output or a list an earlier loop filled (`v<i>_<m>[...]`), or, for a
sum's running total, the value of a later place of the repetition before (`u<m>` before it is
reassigned; set from the value before the block ahead of the loop).  A value used after its
repetition is kept in its list `v<i>_<m>`.
"""

from __future__ import annotations

from dataclasses import dataclass

Token = tuple  # ("t", statement) a value a statement computed, or ("x", stem, index): `stem[index]`
LOOP_NAMES = ("k",)  # names a loop introduces besides u<m>, v<i>_<m>
_LONGEST = 48  # statements per repeated block looked for
_SHORTEST_GAIN = 8  # statements a loop must save
_NESTED_WIDTH = 96  # characters of a value used once that is written into its user instead of named


@dataclass
class Op:
    """`<name> = fn(args)`."""

    fn: str
    args: list[Token]


@dataclass
class Const:
    """`<name> = ca.SX(text)`."""

    text: str


@dataclass
class Call:
    """A call node: `call<k> = [y.nonzeros() for y in fns[...].call([...])]`, one (head, tokens, tail) per input."""

    head: str
    args: list[tuple[str, list[Token], str]]


Statement = Op | Const | Call


class _Printer:
    def __init__(self, statements: list[Statement], outputs: list[list[Token | None]]):
        self.statements = statements
        self.outputs = outputs
        end = len(statements)
        self.uses: list[list[int]] = [[] for _ in statements]
        for i, s in enumerate(statements):
            for token in _tokens(s):
                if token[0] == "t":
                    self.uses[token[1]].append(i)
        for out in outputs:
            for token in out:
                if token is not None and token[0] == "t":
                    self.uses[token[1]].append(end)
        # what two repetitions' statements must share: the operation and where each operand comes from
        self.kinds = [(s.fn, *(t[0] if t[0] == "t" else t[1] for t in s.args)) if isinstance(s, Op) else None
                      for s in statements]
        self.stored: dict[int, Token] = {}  # statement -> ("x", list, repetition): kept by a loop
        self.names: dict[int, str] = {}  # statement -> its temporary `w<j>`, or its expression if nested
        self.temporaries = 0
        self.nested: set[int] = set()  # statements whose names are their expressions
        self.loops = 0

    def resolved(self, token: Token) -> Token:
        return self.stored.get(token[1], token) if token[0] == "t" else token

    def text(self, token: Token) -> str:
        token = self.resolved(token)
        return self.names[token[1]] if token[0] == "t" else f"{token[1]}[{token[2]}]"

    def lines(self, items, wrapped) -> list[str]:
        out, i = [], 0
        while i < len(self.statements):
            s = self.statements[i]
            loop = self._loop(i) if isinstance(s, Op) else None
            if loop is not None:
                out += self._emit(i, *loop)
                i += loop[0] * loop[1]
                continue
            if isinstance(s, Call):
                out.append(s.head)
                for head, tokens, tail in s.args:
                    out += wrapped(head, items([self.text(t) for t in tokens]), tail, "        ") if tokens \
                        else [head + tail]
                out.append("])]")
            else:
                value = self._value(s, out)
                if self._nested(i, value):
                    self.names[i] = value
                    self.nested.add(i)
                else:
                    out.append(f"{self._named(i)} = {value}")
            i += 1
        return out

    def _named(self, i: int) -> str:
        self.names[i] = f"w{self.temporaries}"
        self.temporaries += 1
        return self.names[i]

    def _nested(self, i: int, value: str) -> bool:
        """Whether statement i's value is written into the one operation that uses it, `mul(add(a, b), c)`.

        Fewer lines compile faster (Python's compiler takes about 20 us a statement, most of a package's
        import).  Only a value with one use, by a straight-line operation, a call, an output or as the value
        before a loop, qualifies (a loop's operand used once is only that): it is still built once, in the
        same graph.
        """
        return len(self.uses[i]) == 1 and len(value) <= _NESTED_WIDTH

    def _value(self, s: Op | Const, out: list[str]) -> str:
        """`fn(args)` with its nested operands, the longest named first (a line of their own, in `out`)
        while it is wider than _NESTED_WIDTH."""
        if isinstance(s, Const):
            return f"ca.SX({s.text})"
        while True:
            value = f"{s.fn}({', '.join(self.text(a) for a in s.args)})"
            nested = [a[1] for a in s.args if a[0] == "t" and a[1] in self.nested]
            if len(value) <= _NESTED_WIDTH or not nested:
                return value
            longest = max(nested, key=lambda d: len(self.names[d]))
            text = self.names[longest]
            self.nested.discard(longest)
            out.append(f"{self._named(longest)} = {text}")

    # ---------------------------------------------------------------- finding a loop

    def _loop(self, p: int) -> tuple[int, int, list] | None:
        """(block length L, repetitions K, operand pattern) of the best loop starting at p, if any."""
        best, n, kinds, found = None, len(self.statements), self.kinds, []
        for length in range(1, min(_LONGEST, (n - p) // 3) + 1):
            if kinds[p + length] != kinds[p] or kinds[p + 2 * length] != kinds[p] or \
                    kinds[p:p + length] != kinds[p + length:p + 2 * length] or any(length % f == 0 for f in found):
                continue  # (a multiple of a block that repeats covers no more)
            pattern = self._pattern(p, length)
            if pattern is None:
                continue
            found.append(length)
            count = 2
            while p + (count + 1) * length <= n and self._repeats(p, length, count, pattern):
                count += 1
            if count >= 3 and length * (count - 1) >= _SHORTEST_GAIN and \
                    (best is None or length * count > best[0] * best[1]):
                best = (length, count, pattern)
        return best

    def _operand(self, p: int, length: int, k: int, m: int, j: int, pattern) -> tuple | None:
        """The class of operand j of statement m in repetition k: ("u", m') a value of the same repetition,
        ("fixed", token) the same value in every repetition, ("x", stem, a, b) the nonzero a + b k."""
        first = self.resolved(self.statements[p + m].args[j])
        this = self.resolved(self.statements[p + k * length + m].args[j])
        previous = p + (k - 1) * length
        if this[0] == "t" and previous <= this[1] < previous + length and not (first[0] == "t" and first[1] >= p):
            carried = this[1] - previous  # the value of statement `carried` in the repetition before
            expected = pattern[m][j] if pattern is not None else ("carry", carried, first)
            return expected if carried >= m and expected == ("carry", carried, first) else None
        if first[0] == "t":
            d = first[1]
            if p <= d < p + m:
                return ("u", d - p) if this == ("t", d + k * length) else None
            return ("fixed", first) if d < p and this == first else None
        if this[0] != "x" or this[1] != first[1]:
            return None
        stride = this[2] - first[2] if pattern is None else pattern[m][j][3]
        return ("x", first[1], first[2], stride) if this[2] == first[2] + k * stride else None

    def _statement_matches(self, p: int, length: int, k: int, m: int) -> bool:
        a, b = self.statements[p + m], self.statements[p + k * length + m]
        return isinstance(a, Op) and isinstance(b, Op) and b.fn == a.fn and len(b.args) == len(a.args)

    def _pattern(self, p: int, length: int) -> list | None:
        pattern = []
        for m in range(length):
            if not self._statement_matches(p, length, 1, m):
                return None
            row = [self._operand(p, length, 1, m, j, None) for j in range(len(self.statements[p + m].args))]
            if any(c is None for c in row):
                return None
            pattern.append(row)
        carries = {(c[1], c[2]) for row in pattern for c in row if c[0] == "carry"}
        return pattern if len(carries) == len({m for m, _ in carries}) else None  # one first value per carry

    def _repeats(self, p: int, length: int, k: int, pattern) -> bool:
        for m in range(length):
            if not self._statement_matches(p, length, k, m):
                return False
            for j, expected in enumerate(pattern[m]):
                if self._operand(p, length, k, m, j, pattern) != expected:
                    return False
        return True

    # ---------------------------------------------------------------- printing one

    def _emit(self, p: int, length: int, count: int, pattern) -> list[str]:
        self.loops += 1
        lists = {}
        for m in range(length):
            if any(u >= p + (k + 1) * length for k in range(count) for u in self.uses[p + k * length + m]):
                lists[m] = f"v{self.loops}_{m}"
        out = [f"{', '.join(lists.values())} = {', '.join('[]' for _ in lists)}"] if lists else []
        carries = sorted({(c[1], c[2]) for row in pattern for c in row if c[0] == "carry"})
        out += [f"u{m} = {self.text(first)}" for m, first in carries]  # the repetition before the first
        out.append(f"for k in range({count}):")
        for m in range(length):
            args = []
            for c in pattern[m]:
                if c[0] in ("u", "carry"):
                    args.append(f"u{c[1]}")
                elif c[0] == "fixed":
                    args.append(self.text(c[1]))
                else:
                    args.append(f"{c[1]}[{_affine(c[2], c[3])}]")
            out.append(f"    u{m} = {self.statements[p + m].fn}({', '.join(args)})")
        out += [f"    {name}.append(u{m})" for m, name in lists.items()]
        for k in range(count):
            for m, name in lists.items():
                self.stored[p + k * length + m] = ("x", name, k)
        return out


def _affine(a: int, b: int) -> str:
    if b == 0:
        return str(a)
    step = "k" if abs(b) == 1 else f"{abs(b)} * k"
    if a == 0:
        return step if b > 0 else f"-{step}"
    return f"{a} {'+' if b > 0 else '-'} {step}"


def _tokens(s: Statement) -> list[Token]:
    if isinstance(s, Op):
        return s.args
    if isinstance(s, Call):
        return [t for _, tokens, _ in s.args for t in tokens]
    return []


def render(statements: list[Statement], outputs: list[list[Token | None]], items, wrapped) -> tuple[
        list[str], list[list[str]]]:
    """The body's lines and each output's nonzeros as text ("0.0" where CasADi writes none).

    `items` and `wrapped` are the printer's list compression and line wrapping (python_source.py)."""
    printer = _Printer(statements, outputs)
    lines = printer.lines(items, wrapped)
    return lines, [[printer.text(t) if t is not None else "0.0" for t in out] for out in outputs]
