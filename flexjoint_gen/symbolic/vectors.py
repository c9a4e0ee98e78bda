"""Stage 2 (symbolic): the entry-wise algebra of 3-vectors and 3x3 matrices (lists), one for both
symbolic back ends.

Entries are Python numbers, SymPy expressions (kinematics.py, newton_euler.py: the regressor) or
CasADi SX (spatial.py, articulated.py, recursive.py: the O(n) recursions).  Python numbers fold,
so the zero and unit entries of frames at multiples of pi/2 cost no operation; anything else is
combined with its own `+` and `*` (SymPy keeps its canonical form, SX its graph).
"""

from __future__ import annotations


def is_num(a) -> bool:
    return isinstance(a, (int, float))


def mul(a, b):
    if is_num(a) and is_num(b):
        return a * b
    if is_num(b):
        a, b = b, a
    if is_num(a):
        return 0 if a == 0 else b if a == 1 else -b if a == -1 else a * b
    return a * b


def add(a, b):
    if is_num(a) and a == 0:
        return b
    if is_num(b) and b == 0:
        return a
    return a + b


def sub(a, b):
    return add(a, mul(-1, b))


def dot(a, b):
    acc = 0
    for x, y in zip(a, b):
        acc = add(acc, mul(x, y))
    return acc


def mv(m, v) -> list:
    return [dot(row, v) for row in m]


def tr(m) -> list:
    return [[m[j][i] for j in range(3)] for i in range(3)]


def mm(a, b) -> list:
    bt = tr(b)
    return [[dot(a[i], bt[j]) for j in range(3)] for i in range(3)]


def vadd(a, b) -> list:
    return [add(x, y) for x, y in zip(a, b)]


def vsub(a, b) -> list:
    return [sub(x, y) for x, y in zip(a, b)]


def madd(a, b) -> list:
    return [[add(a[i][j], b[i][j]) for j in range(3)] for i in range(3)]


def skew(p) -> list:
    return [[0, mul(-1, p[2]), p[1]], [p[2], 0, mul(-1, p[0])], [mul(-1, p[1]), p[0], 0]]


def cross(a, b) -> list:
    return mv(skew(a), b)


def symmetric(upper) -> list:
    """A symmetric 3x3 from a function of (i, j), evaluated for i <= j only."""
    entries = {(i, j): upper(i, j) for i in range(3) for j in range(i, 3)}
    return [[entries[min(i, j), max(i, j)] for j in range(3)] for i in range(3)]


def congruence(r, a) -> list:
    """r a r^T for a symmetric a, upper triangle only."""
    ra = mm(r, a)
    return symmetric(lambda i, j: dot(ra[i], r[j]))


def mtv(m, v) -> list:
    """m^T v."""
    return mv(tr(m), v)
