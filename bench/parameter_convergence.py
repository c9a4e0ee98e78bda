"""Do the switching-free controllers' estimates converge to the truth?  Single link, the `sines` case.

For singular_perturbation and backstepping: 60 s of the package's `sines` reference (two sines,
persistently exciting for the 3 base parameters and K) at K x 0.1, 1, 10, 100, each from 4 seeded
random initial estimates (+-50 % per entry of [P; K]); prints the worst |P^/P - 1| per parameter and
|K^/K - 1| at 60 s (Markdown) and writes the figure of P^/P and K^/K against time for the first seed
at 1x (docs/figures/parameter_convergence.png).

    python bench/parameter_convergence.py [--out docs/figures/parameter_convergence.png] [--t-end 60]
    python bench/parameter_convergence.py --composite 0 --out /tmp/no_composite.png   # tracking terms alone
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from flexjoint_gen.runtime import load_package, simulate  # noqa: E402
from flexjoint_gen.runtime.cases import case_reference  # noqa: E402
from flexjoint_gen.runtime.config import controller_config  # noqa: E402
from flexjoint_gen.runtime.result import compute_metrics  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CONTROLLERS = ("singular_perturbation", "backstepping")
SCALES = (0.1, 1.0, 10.0, 100.0)
SEEDS = 4


def run(pkg, controller: str, scale: float, seed: int, t_end: float, composite: float | None = None):
    n, r, p = pkg.N_JOINTS, len(pkg.BASE_PARAMETER_NAMES), pkg.BASE_PARAMETER_VALUES
    k = scale * pkg.STIFFNESS
    error = np.random.default_rng([2, seed]).uniform(-0.5, 0.5, r + n)
    table = dict(pkg.MODEL["controller"]["table"])
    table["initial_estimates"] = {"P": ((1 + error[:r]) * p).tolist(), "K": ((1 + error[r:]) * k).tolist()}
    if composite is not None:  # the prediction-error gain of P^ (0: the tracking terms alone)
        table[controller] = dict(table.get(controller, {})) | {"composite": composite}
    return simulate(pkg, case_reference(pkg, "sines", t_end), controller, t_end=t_end, plant={"K": k},
                    config=controller_config(pkg, table), progress=False), k


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "docs" / "figures" / "parameter_convergence.png"))
    parser.add_argument("--t-end", type=float, default=60.0)
    parser.add_argument("--composite", type=float, default=None, help="override the composite rule (0: off)")
    args = parser.parse_args()
    pkg = load_package(ROOT / "generated" / "single_link")
    p, names = pkg.BASE_PARAMETER_VALUES, pkg.BASE_PARAMETER_NAMES
    print(f"| controller | K scale | worst |P^/P - 1| at {args.t_end:g} s ({', '.join(names)}) | worst |K^/K - 1| "
          "| within 10 % | final error [rad] | peak torque [N m] |")
    print("|---|---|---|---|---|---|---|")
    shown = {}
    for controller in CONTROLLERS:
        for scale in SCALES:
            p_err, k_err, final, peak = np.zeros(len(p)), 0.0, 0.0, 0.0
            for seed in range(SEEDS):
                res, k = run(pkg, controller, scale, seed, args.t_end, args.composite)
                p_err = np.maximum(p_err, np.abs(res.P_hat[-1] / p - 1))
                k_err = max(k_err, float(np.max(np.abs(np.r_[res.Kl_hat[-1], res.Km_hat[-1]] / np.r_[k, k] - 1))))
                m = compute_metrics(res)
                final, peak = max(final, m["final_error"]), max(peak, m["max_abs_torque"])
                if scale == 1.0 and seed == 0:
                    shown[controller] = (res, k)
            within = bool(np.all(p_err < 0.1) and k_err < 0.1)
            print(f"| {controller} | {scale:g}x | {', '.join(f'{e:.3f}' for e in p_err)} | {k_err:.4f} | "
                  f"{'yes' if within else 'no'} | {final:.1e} | {peak:.1f} |")
    figure(shown, p, names, Path(args.out))
    print(f"\nfigure: {args.out}")


def figure(shown: dict, p: np.ndarray, names, out: Path) -> None:
    fig, axes = plt.subplots(1, len(shown), figsize=(11, 3.6), sharey=True)
    for ax, (controller, (res, k)) in zip(np.atleast_1d(axes), shown.items(), strict=True):
        for j, name in enumerate(names):
            ax.plot(res.t, res.P_hat[:, j] / p[j], label=f"{name}^ / {name}")
        ax.plot(res.t, res.Kl_hat[:, 0] / k[0], "k--", label="K_l^ / K")
        if not np.allclose(res.Km_hat, res.Kl_hat):
            ax.plot(res.t, res.Km_hat[:, 0] / k[0], "k:", label="K_m^ / K")
        ax.axhspan(0.9, 1.1, color="0.9", zorder=0)
        ax.set(title=f"{controller}, sines, K x 1 (seed 0)", xlabel="t [s]", ylim=(0.3, 1.7))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right", ncol=2)
    np.atleast_1d(axes)[0].set_ylabel("estimate / truth (band: +-10 %)")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
