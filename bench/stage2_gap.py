"""Stage 2's gap, measured: how often eq 23 holds in a nominal run, and how often the literal rule switches.

Eq 22 is exact (eq 1 + eq 2); with eq 40 in eq 2, D_m e_m'' = K (q_m - q) - (Ybar P^ + k_D s - lambda):
tau cancels, so eq 23 (mu_min <= e_m'' <= mu_max) assumes that the spring already delivers
Ybar P^ + k_D s to within D_m mu (docs/method.md).  Replays the paper's single-link tracking case
(adaptive, the description's settings, 20 s) and evaluates e_m'' = q_md^'' - q_m'' at every stage-2
sample with the package's `motor_reference` and `plant` Functions and the applied tau; then counts
the stage switches of `simulate` on the paper's two cases for each switching rule.

    .venv/bin/python bench/stage2_gap.py
"""

from __future__ import annotations

import numpy as np

from flexjoint_gen.pipeline import cached_package_dir
from flexjoint_gen.resources import robots_dir
from flexjoint_gen.runtime import load_package, simulate
from flexjoint_gen.runtime.cases import case_reference
from flexjoint_gen.runtime.config import controller_config
from flexjoint_gen.runtime.references import as_reference

T_END = 20.0


def eq23_replay(pkg) -> None:
    f, name = pkg.functions(), pkg.NAME
    ref = case_reference(pkg, "tracking", T_END)
    res = simulate(pkg, ref, t_end=T_END, progress=False)
    cfg = controller_config(pkg)
    g = cfg.gains
    refs = as_reference(ref, pkg.N_JOINTS)(res.t)
    truth = {"P": pkg.BASE_PARAMETER_VALUES, "K": pkg.STIFFNESS, "Dm": pkg.MOTOR_INERTIA, "Bm": pkg.MOTOR_DAMPING}
    n = pkg.N_JOINTS
    stage2 = np.flatnonzero(res.stage.astype(int) == 2)
    em2, residual = [], []
    for k in stage2:
        x = np.concatenate([res.q[k], res.dq[k], res.qm[k], res.dqm[k]])
        ddqm = np.array(f[f"{name}_plant"](x=x, tau=res.tau[k], **truth)["dx"]).ravel()[3 * n:]
        r = dict(zip(("qd", "dqd", "ddqd", "d3qd", "d4qd"), refs[:, k]))
        ddqmd = np.array(f[f"{name}_motor_reference"](**r, P_hat=res.P_hat[k], Kl_hat=res.Kl_hat[k])["ddqmd"]).ravel()
        em2.append(ddqmd - ddqm)
        s = res.s[k]
        eta, deta = r["dqd"] + g.kv1 * (r["qd"] - res.q[k]), r["ddqd"] + g.kv1 * (r["dqd"] - res.dq[k])
        ybar = np.array(f[f"{name}_regressor"](q=res.q[k], dq=res.dq[k], dq_ref=eta, ddq_ref=deta)["Y"])
        lam = 0.5 * pkg.MOTOR_INERTIA * (np.sign(s) * (cfg.mu_min - cfg.mu_max) + cfg.mu_min + cfg.mu_max)
        spring = pkg.STIFFNESS * (res.qm[k] - res.q[k])
        residual.append(pkg.MOTOR_INERTIA * em2[-1] - (spring - (ybar @ res.P_hat[k] + g.kD * s - lam)))
    em2 = np.array(em2)
    outside = np.any((em2 < cfg.mu_min) | (em2 > cfg.mu_max), axis=1)
    print(f"{name} tracking, {T_END:g} s: {stage2.size} of {res.nsamples} samples in stage 2; eq 23 "
          f"(mu in [{cfg.mu_min[0]:g}, {cfg.mu_max[0]:g}]) violated in {outside.sum()} "
          f"({100 * outside.mean():.1f} %); |e_m''| median {np.median(np.abs(em2)):.3g}, "
          f"max {np.max(np.abs(em2)):.3g} rad/s^2")
    print(f"  D_m e_m'' = K (q_m - q) - (Ybar P^ + k_D s - lambda): max residual {np.max(np.abs(residual)):.1e}")


def switch_rates(pkg) -> None:
    for case in ("regulation", "tracking"):
        for rule in ("literal", "hysteresis", "blend"):
            m = simulate(pkg, case_reference(pkg, case, T_END), t_end=T_END, switching=rule,
                         progress=False).metrics
            print(f"  {case:<10} {rule:<10} {m['stage_switches']:>5} switches in {m['t_end']:g} s = "
                  f"{m['stage_switches'] / m['t_end']:.1f} per second")


def main() -> None:
    pkg = load_package(cached_package_dir(robots_dir() / "single_link.toml"))
    eq23_replay(pkg)
    switch_rates(pkg)


if __name__ == "__main__":
    main()
