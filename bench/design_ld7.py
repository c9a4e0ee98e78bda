"""Re-derive the runtime's default integrator ld7 (runtime/step.py) and tabulate its properties beside Tsit5's.

ld7 is a seven-stage explicit Runge-Kutta method: unknowns the 21 entries of A below the diagonal and the
7 weights b; equality constraints every order condition up to order five (b . Phi(t) = 1 / gamma(t) for the
17 rooted trees t of order <= 5, Hairer, Norsett & Wanner, Solving ODEs I, Thm. II.2.13) and the two linear
ones b A^5 1 = 1/720, b A^6 1 = 1/5040 (R(z) = e^z's Taylor polynomial to z^7); objective the squared norm
of the error coefficients tau(t) = (b . Phi(t) - 1 / gamma(t)) / sigma(t) of order 6 plus 0.1 times those of
order 7 (plus 1e-8 |v|^2 to fix a solution), solved by IPOPT (CasADi) from seeded random starts, then a
Newton projection onto the constraints.  The best start is compared with TABLEAUS["ld7"].

    python bench/design_ld7.py [--seed 1] [--starts 30] [--quiet]

(each start's outcome on stderr unless --quiet; 3 to 6 minutes on 2 busy cores)

The table: per method, the largest order-condition residual up to its order, ||tau_6||, ||tau_7||, and on
the imaginary axis (an undamped spring mode, y = h omega) |R(iy)| - 1 and |R(iy) - e^(iy)| at y = 0.47 and
0.78 (the Panda's fastest spring at 1 kHz: 2 and 1 substeps) and the end of the stable stretch.
"""

from __future__ import annotations

import argparse
import math
import sys

import casadi as ca
import numpy as np

from flexjoint_gen.runtime.step import ORDER, butcher_arrays

STAGES = 7
WEIGHT_7 = 0.1


def trees(order: int) -> list[tuple]:
    """The rooted trees with `order` nodes, each a tuple of its root's subtrees (by size, then structure);
    listed in the order of their text (the order the constraints reach IPOPT in)."""
    if order == 1:
        return [()]
    found = set()

    def forests(nodes: int, largest):
        if nodes == 0:
            yield ()
        for part in range(nodes, 0, -1):
            for tree in trees(part):
                if largest is None or (part, tree) <= largest:
                    for rest in forests(nodes - part, (part, tree)):
                        yield (tree, *rest)

    for children in forests(order - 1, None):
        found.add(tuple(sorted(children, key=lambda t: (size(t), t))))
    return sorted(found, key=str)


def size(tree: tuple) -> int:
    return 1 + sum(size(c) for c in tree)


def gamma(tree: tuple) -> int:
    return size(tree) * math.prod(gamma(c) for c in tree)


def sigma(tree: tuple) -> int:
    """The tree's symmetry: the product over distinct subtrees of (multiplicity)! sigma(subtree)^multiplicity."""
    return math.prod(math.factorial(tree.count(c)) * sigma(c) ** tree.count(c) for c in set(tree))


def elementary_weights(a, b, ones):
    """order -> [b . Phi(t) for the trees of that order] (numpy arrays or CasADi SX), Phi(t) = the
    product over t's subtrees c of A Phi(c), shared between the orders."""
    symbolic = isinstance(b, ca.SX)
    dot, product = (ca.dot, ca.mtimes) if symbolic else (np.dot, np.matmul)
    memo = {}

    def phi(tree):
        if tree not in memo:
            out = ones
            for c in tree:
                out = out * product(a, phi(c))
            memo[tree] = out
        return memo[tree]
    return lambda order: [dot(b, phi(t)) for t in trees(order)]


def design(seed: int, starts: int, quiet: bool) -> np.ndarray:
    """The best (smallest ||tau_6||) feasible start's coefficients, A's lower triangle row by row then b."""
    lower = [(i, j) for i in range(STAGES) for j in range(i)]
    v = ca.SX.sym("v", len(lower) + STAGES)
    a = ca.SX.zeros(STAGES, STAGES)
    for k, (i, j) in enumerate(lower):
        a[i, j] = v[k]
    b, ones = v[len(lower):], ca.SX.ones(STAGES, 1)
    weights = elementary_weights(a, b, ones)
    g = [w - 1.0 / gamma(t) for k in range(1, 6) for w, t in zip(weights(k), trees(k))]
    power = ones
    for k in range(1, 7):
        power = ca.mtimes(a, power)
        if k >= 5:
            g.append(ca.dot(b, power) - 1.0 / math.factorial(k + 1))
    g = ca.vertcat(*g)
    tau = {k: ca.vertcat(*[(w - 1.0 / gamma(t)) / sigma(t) for w, t in zip(weights(k), trees(k))])
           for k in (6, 7)}
    objective = ca.sumsqr(tau[6]) + WEIGHT_7 * ca.sumsqr(tau[7]) + 1e-8 * ca.sumsqr(v)
    solver = ca.nlpsol("ld7", "ipopt", {"x": v, "f": objective, "g": g},
                       {"ipopt.print_level": 0, "print_time": 0, "ipopt.tol": 1e-14, "ipopt.max_iter": 3000,
                        "ipopt.sb": "yes"})
    check = ca.Function("check", [v], [g, ca.norm_2(tau[6]), ca.norm_2(tau[7]), ca.jacobian(g, v)])
    rng = np.random.default_rng(seed)
    best = (np.inf, None)
    for start in range(starts):
        c = np.concatenate([[0.0], np.sort(rng.uniform(0.05, 1.0, STAGES - 2)), [1.0]])
        a0 = np.zeros((STAGES, STAGES))
        for i in range(1, STAGES):
            share = rng.uniform(0, 1, i)
            a0[i, :i] = c[i] * share / share.sum()
        x = np.array(solver(x0=np.concatenate([[a0[i, j] for i, j in lower], rng.uniform(0, 0.3, STAGES)]),
                            lbg=0, ubg=0)["x"]).ravel()
        for _ in range(5):  # Newton onto the constraints (minimum-norm steps)
            r, _, _, jac = check(x)
            x = x - np.linalg.lstsq(np.array(jac), np.array(r).ravel(), rcond=None)[0]
        r, tau6, _, _ = check(x)
        residual, tau6 = float(np.max(np.abs(np.array(r)))), float(tau6)
        if not quiet:
            print(f"start {start + 1}/{starts}: {solver.stats()['return_status']}, residual {residual:.1e}, "
                  f"||tau_6|| {tau6:.3e}", file=sys.stderr, flush=True)
        if residual < 1e-14 and tau6 < best[0]:
            best = (tau6, x)
    return best[1]


def stability(a: np.ndarray, b: np.ndarray, y: float) -> complex:
    return 1 + 1j * y * b @ np.linalg.solve(np.eye(len(b)) - 1j * y * a, np.ones(len(b)))


def row(name: str, a: np.ndarray, b: np.ndarray, order: int) -> str:
    weights = elementary_weights(a, b, np.ones(len(b)))
    residual = max(abs(w - 1.0 / gamma(t)) for k in range(1, order + 1) for w, t in zip(weights(k), trees(k)))
    tau = {k: np.linalg.norm([(w - 1.0 / gamma(t)) / sigma(t) for w, t in zip(weights(k), trees(k))])
           for k in (6, 7)}
    ys = np.linspace(1e-3, 3.5, 35000)
    amplifying = ys[[abs(stability(a, b, y)) > 1 + 1e-14 for y in ys]]
    cells = [f"{abs(stability(a, b, y)) - 1:.1e} / {abs(stability(a, b, y) - np.exp(1j * y)):.1e}"
             for y in (0.47, 0.78)]
    end = f"{amplifying[0]:.3f}" if amplifying.size else "> 3.5"
    return (f"| {name} | {len(b)} | {order} | {residual:.1e} | {tau[6]:.2e} | {tau[7]:.2e} | {cells[0]} | {cells[1]} "
            f"| {end} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--starts", type=int, default=30)
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args()
    print(f"command: python bench/design_ld7.py --seed {args.seed} --starts {args.starts}; casadi {ca.__version__}\n")
    x = design(args.seed, args.starts, args.quiet)
    a_stored, b_stored = butcher_arrays("ld7")
    stored = np.concatenate([a_stored[np.tril_indices(STAGES, -1)], b_stored])
    if x is None:
        print("no start met the constraints to 1e-14")
    else:
        print(f"best start against TABLEAUS['ld7']: max |coefficient difference| {np.max(np.abs(x - stored)):.1e}\n")
    print("| method | stages | order | max order residual | norm tau_6 | norm tau_7 "
          "| y = 0.47: abs R - 1 / abs(R - e^iy) | y = 0.78: same | R amplifies beyond y |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in ("ld7", "tsit5", "rk4"):
        print(row(name, *butcher_arrays(name), ORDER[name]))


if __name__ == "__main__":
    main()
