"""Stage 2 (symbolic): the raw regressor -> the base parameters (Gautier's numerical method).

The raw parameters (10 inertial per body + one viscous friction per joint)
are not identifiable; the base parameters are found numerically the standard
way: stack Y_raw at random states, QR without pivoting in the raw order, keep
the columns with a non-negligible diagonal of R, and express the others in
them,  Y_dep = Y_ind beta,  so that  Y_raw P_raw = Y_ind (P_ind + beta P_dep).
The grouping beta is kept as data: base values follow from any raw values.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import sympy as sp

from .kinematics import JointSymbols

RANK_TOLERANCE = 1e-8  # |R_ii| / max |R_jj| below this: the column depends on the previous ones
GROUPING_DIGITS = 10  # beta is rounded so that BLAS round-off never reaches the generated files
SAMPLE_SEED = 20240601

Evaluate = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class BaseParameters:
    """P_base = grouping @ P_raw (grouping = [I beta] up to column order)."""

    names: tuple[str, ...]
    independent: tuple[int, ...]  # raw column index of each base parameter
    grouping: np.ndarray  # r x p_raw
    values: np.ndarray  # base values from the description

    def terms(self, raw_names: tuple[str, ...]) -> list[list[tuple[str, float]]]:
        """For each base parameter, the raw parameters it combines and their coefficients."""
        return [[(raw_names[j], float(c)) for j, c in enumerate(row) if c != 0] for row in self.grouping]


def numeric_regressor(symbols: JointSymbols, definitions: list, columns: list[list[sp.Expr]]) -> Evaluate:
    """A vectorised numpy function (q, dq, dq_ref, ddq_ref) -> Y of shape (N, n, len(columns))."""
    n = len(symbols.q)
    flat = [col[k] for k in range(n) for col in columns]
    fn = sp.lambdify(symbols.all(), flat, modules="numpy",
                     cse=lambda exprs: (definitions, list(exprs)), docstring_limit=0)

    def evaluate(q, dq, dq_ref, ddq_ref):
        args = [a[:, i] for a in (q, dq, dq_ref, ddq_ref) for i in range(n)]
        values = fn(*args)
        stacked = np.stack([np.broadcast_to(np.asarray(v, dtype=float), (q.shape[0],)) for v in values], axis=1)
        return stacked.reshape(q.shape[0], n, len(columns))

    return evaluate


def random_states(n: int, count: int, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    q = rng.uniform(-np.pi, np.pi, (count, n))
    return q, rng.normal(size=(count, n)), rng.normal(size=(count, n)), rng.normal(size=(count, n))


def find_base_parameters(raw_names: tuple[str, ...], raw_values: np.ndarray, n: int,
                         evaluate: Evaluate) -> BaseParameters:
    """Gautier's numerical reduction (module docstring) of the raw regressor `evaluate`.

    Deterministic: fixed seed, and beta rounded to GROUPING_DIGITS significant digits.
    """
    p = len(raw_names)
    count = 3 * p // n + 20
    stacked = evaluate(*random_states(n, count, np.random.default_rng(SAMPLE_SEED))).reshape(count * n, p)
    threshold = RANK_TOLERANCE * float(np.sqrt(np.einsum("ij,ij->j", stacked, stacked)).max())
    for _ in range(4):  # until the basis holds exactly the independent columns: |R_cc| > RANK_TOLERANCE max |R_jj|
        r = _triangular_factor(stacked, threshold)
        diag = np.abs(np.diag(r))
        if threshold == RANK_TOLERANCE * diag.max():
            break
        threshold = RANK_TOLERANCE * diag.max()
    independent = [c for c in range(p) if diag[c] > threshold]
    dependent = [c for c in range(p) if c not in independent]
    beta = _back_substitution(r[np.ix_(independent, independent)], r[np.ix_(independent, dependent)])
    beta = np.array([[_round(b) for b in row] for row in beta]).reshape(len(independent), len(dependent))
    grouping = np.zeros((len(independent), p))
    for row, c in enumerate(independent):
        grouping[row, c] = 1.0
        grouping[row, dependent] = beta[row]
    names = tuple(raw_names[c] + ("R" if np.any(beta[row] != 0) else "")
                  for row, c in enumerate(independent))
    return BaseParameters(names, tuple(independent), grouping, grouping @ raw_values)


def _triangular_factor(a: np.ndarray, threshold: float) -> np.ndarray:
    """R of a = Q R (no pivoting, columns in order) by Gram-Schmidt with one re-orthogonalisation, over the
    columns with |R_cc| > threshold only: a column below it depends on the earlier ones and joins no basis.

    Written with einsum, not LAPACK: the matrix is small (a few hundred rows), and OpenBLAS's threads
    can take a second to answer a call of its QR on a loaded machine.
    """
    rows, p = a.shape
    basis = np.zeros((rows, p))
    r = np.zeros((p, p))
    for c in range(p):
        v = a[:, c].copy()
        for _ in range(2):
            h = np.einsum("ij,i->j", basis[:, :c], v)
            v -= np.einsum("ij,j->i", basis[:, :c], h)
            r[:c, c] += h
        r[c, c] = float(np.sqrt(np.einsum("i,i->", v, v)))
        if r[c, c] > threshold:
            basis[:, c] = v / r[c, c]
    return r


def _back_substitution(u: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with u x = b for an upper triangular u (the grouping beta: Y_dep = Y_ind beta)."""
    x = np.zeros(b.shape)
    for i in range(u.shape[0] - 1, -1, -1):
        x[i] = (b[i] - np.einsum("j,jk->k", u[i, i + 1:], x[i + 1:])) / u[i, i]
    return x


def _round(x: float) -> float:
    if abs(x) < 1e-9:
        return 0.0
    return float(f"{x:.{GROUPING_DIGITS}g}")
