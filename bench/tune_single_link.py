"""Gain search for the paper's single-link example (section 4, Table 1).

The paper gives no gains, so they are found here by simulation and stored in
robots/single_link.toml's `[controller]` table.

What is searched
    The adaptive two-stage controller's gains (eqs 7-9, 36, 40), ONE set for
    both of the paper's cases:
        kv1, kv2, kd1, kd2, kD        positive joint gains
        gamma = [gP, gP, gP, gK, gK]  stage-1 adaptation gain over [P; K_l; K_m]
                                      (P = [ZZ1 = J_l, MX1 = h/g, FV1 = C_l])
        lambda = lam                  stage-2 adaptation gain over P
    1. a coarse log-uniform random search over the box `RANGES`
       (numpy.random.default_rng(seed), seed printed), nominal objective J;
    2. refinement: log-normal perturbations of the best candidates, with a
       shrinking spread (`REFINE_SIGMAS`), ranked by the robust objective
       J_rob = max of J at the candidate and at `ROBUST_DRAWS` fixed random
       rescalings of all its gains by factors in [0.9, 1.1] (the same draws for
       every candidate). The literal switching rule chatters, and the stage-1
       term s_m s^T / ||s_m||^2 gives torque spikes whenever ||s_m||^2 lands just
       above eps while |s| is large, so a nominally good point can be fragile;
    3. the finalists are checked on the 60 s tracking run and for sensitivity
       (every gain scaled by 0.9 and 1.1 in turn); the chosen set is the
       finalist with the best worst-case score over all those checks.
    Every candidate is rounded to 4 significant digits before it is simulated,
    so the stored gains are exactly the evaluated ones.
    The PD-with-gravity-compensation baseline ("pd_gravity") gets its own small
    log-grid search over (pd_kp, pd_kd) so the comparison is fair.

Objective (smaller is better; < 1 means every target is met)
    J = max(e_reg / 1e-2, e_trk20 / 2e-2) * (1 + 10 max(0, T / 50 - 1) + 10 max(0, B / 10 - 1))
    e_reg   final_error (max over joints of mean |e| over the last 2 s) of q_d = 1, t_end = 20 s
    e_trk20 final_error of q_d = cos(pi t / 2), t_end = 20 s
    T       max |tau| over both runs (limit 50 N m)
    B       max over time of |P^_i| / P_i and K^ / K (estimates must stay within 10x)
    a run that diverges (SimulationDiverged) scores infinity.
    Finalists add e_trk60 / 1e-2 (tracking, t_end = 60 s) to the max.
    PD baseline: smallest tracking final_error (20 s) with max |tau| <= 50 in both cases.

Fixed paper settings (never searched)
    Ts = 0.01 s (zero-order hold), eps = 0.1, mu_min = -1, mu_max = 1, literal switching
    rule on ||s_m||^2 vs eps, initial estimates P^(0) = 0.5 P and K^(0) = 1.5 K
    (K_l^ and K_m^), J_m and B_m known, rest start (q = q_m = 0).

The report also gives, for the chosen gains, the hysteresis switching rule
(eps_hi = 0.2) and the known-parameter controller (same gains and eps).

    python bench/tune_single_link.py [--samples N] [--seed S] [--jobs J] [--quiet]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from multiprocessing import Pool
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = str(ROOT / "generated" / "single_link")
sys.path.insert(0, str(ROOT))

from flexjoint_gen.runtime.package import load_package  # noqa: E402
from flexjoint_gen.runtime.references import cosine  # noqa: E402
from flexjoint_gen.runtime.simulate import SimulationDiverged, simulate  # noqa: E402

# fixed paper settings
TS, EPS = 0.01, 0.1
INITIAL_ESTIMATES = {"P_scale": 0.5, "K_scale": 1.5}
REGULATION = 1.0
TRACKING = cosine(1)  # q_d = cos(pi t / 2)

# targets
TARGET_REG, TARGET_TRK20, TARGET_TRK60 = 1e-2, 2e-2, 1e-2
TORQUE_LIMIT, ESTIMATE_LIMIT = 50.0, 10.0

# search box (log-uniform). kd2 <= 5 keeps kd2 Ts / J_m <= 1 (J_m = 0.05): the motor loop's
# sampled pole 1 - kd2 Ts / J_m stays in [0, 1), well inside the stability limit kd2 Ts / J_m < 2.
RANGES = {"kv1": (0.3, 10.0), "kv2": (0.3, 20.0), "kd1": (0.1, 30.0), "kd2": (0.1, 5.0),
          "kD": (0.3, 50.0), "gP": (1e-3, 10.0), "gK": (1e-4, 10.0), "lam": (1e-3, 10.0)}
REFINE_SIGMAS = (0.3, 0.15, 0.07)  # log-normal spread of the refinement rounds
REFINE_PARENTS = 8
ROBUST_DRAWS = 4  # rescalings of all gains in the robust objective of the refinement
FINALISTS = 10
PERTURBATION = 0.1  # sensitivity: gains x (1 -/+ 0.1)
PD_KP = np.geomspace(2.0, 100.0, 25)
PD_KD = np.geomspace(0.02, 8.0, 18)  # pd_kd Ts / J_m < 2 as well


# ------------------------------------------------------------- one candidate


def gains_of(c: dict) -> dict:
    """Candidate (flat dict of the searched numbers) -> the `gains` argument of simulate."""
    return {"kv1": c["kv1"], "kv2": c["kv2"], "kd1": c["kd1"], "kd2": c["kd2"], "kD": c["kD"],
            "gamma": [c["gP"]] * 3 + [c["gK"]] * 2, "lambda": c["lam"]}


def run(reference, gains: dict, controller: str = "adaptive", t_end: float = 20.0,
        switching: str = "literal") -> dict:
    """One simulation's metrics, plus the estimate bound B; a divergence is caught and flagged."""
    try:
        res = simulate(PACKAGE, reference, controller=controller, gains=gains, initial_estimates=INITIAL_ESTIMATES,
                       t_end=t_end, Ts=TS, switching=switching, eps=EPS, engine="compiled", progress=False)
    except SimulationDiverged as exc:
        res = exc.result
    m = dict(res.metrics)
    m["diverged"] = bool(res.diverged)
    if res.nsamples:
        p_true, k_true = res.true_parameters, res.true_stiffness
        m["P_ratio"] = float(np.max(np.abs(res.P_hat) / np.abs(p_true)))
        m["K_ratio"] = float(max(np.max(res.Kl_hat / k_true), np.max(res.Km_hat / k_true)))
        m["K_min_ratio"] = float(min(np.min(res.Kl_hat / k_true), np.min(res.Km_hat / k_true)))
        m["P_final"] = res.P_hat[-1].tolist()
        m["K_final"] = [float(res.Kl_hat[-1, 0]), float(res.Km_hat[-1, 0])]
    return m


def penalty(torque: float, bound: float) -> float:
    return 1.0 + 10.0 * max(0.0, torque / TORQUE_LIMIT - 1.0) + 10.0 * max(0.0, bound / ESTIMATE_LIMIT - 1.0)


def score(c: dict, with_60s: bool = False) -> tuple[float, dict]:
    """Objective J of the module docstring and the runs' metrics."""
    g = gains_of(c)
    runs = {"reg": run(REGULATION, g)}
    if runs["reg"]["diverged"]:
        return math.inf, runs
    runs["trk20"] = run(TRACKING, g)
    if runs["trk20"]["diverged"]:
        return math.inf, runs
    ratios = [runs["reg"]["final_error"] / TARGET_REG, runs["trk20"]["final_error"] / TARGET_TRK20]
    if with_60s:
        runs["trk60"] = run(TRACKING, g, t_end=60.0)
        if runs["trk60"]["diverged"]:
            return math.inf, runs
        ratios.append(runs["trk60"]["final_error"] / TARGET_TRK60)
    torque = max(m["max_abs_torque"] for m in runs.values())
    bound = max(max(m["P_ratio"], m["K_ratio"]) for m in runs.values())
    return max(ratios) * penalty(torque, bound), runs


def _score_job(c: dict) -> tuple[float, dict, dict]:
    j, runs = score(c)
    return j, c, runs


def scaled(c: dict, factors: dict) -> dict:
    return {k: v * factors.get(k, 1.0) for k, v in c.items()}


def worst_perturbed(nominal: float, rescaled_scores) -> float:
    """The worst of the nominal J and the J of each rescaled candidate (lazy; stops at the first inf)."""
    worst = nominal
    for j in rescaled_scores:
        if not math.isfinite(worst):
            break
        worst = max(worst, j)
    return worst


def robust_objective(c: dict, draws: list[dict]) -> tuple[float, float, dict]:
    """J_rob: the worst J over the candidate and its rescalings `draws` (stops at the first inf)."""
    j0, runs = score(c)
    return worst_perturbed(j0, (score(scaled(c, f))[0] for f in draws)), j0, runs


def _robust_job(args: tuple[dict, list]) -> tuple[float, dict, dict, float]:
    c, draws = args
    worst, j0, runs = robust_objective(c, draws)
    return worst, c, runs, j0


def final_check(c: dict, draws: list[dict]) -> tuple[float, float, dict]:
    """Nominal J with the 60 s run, and the worst J over the draws and one-at-a-time +-10 % changes."""
    j0, runs = score(c, with_60s=True)
    one_at_a_time = [{key: f} for key in RANGES for f in (1.0 - PERTURBATION, 1.0 + PERTURBATION)]
    return worst_perturbed(j0, (score(scaled(c, f))[0] for f in draws + one_at_a_time)), j0, runs


def _final_job(args: tuple[dict, list]) -> tuple[float, float, dict, dict]:
    c, draws = args
    worst, j0, runs = final_check(c, draws)
    return worst, j0, c, runs


def _pd_job(kpkd: tuple[float, float]) -> tuple[float, float, float, dict, dict]:
    g = {"pd_kp": kpkd[0], "pd_kd": kpkd[1]}
    reg, trk = run(REGULATION, g, "pd_gravity"), run(TRACKING, g, "pd_gravity")
    torque = max(reg["max_abs_torque"], trk["max_abs_torque"])
    ok = not (reg["diverged"] or trk["diverged"]) and torque <= TORQUE_LIMIT
    return (trk["final_error"] if ok else math.inf), kpkd[0], kpkd[1], reg, trk


# ------------------------------------------------------------- search


def round4(x: float) -> float:
    return float(f"{x:.4g}")


def sample_box(rng: np.random.Generator, n: int) -> list[dict]:
    lo = np.log([a for a, _ in RANGES.values()])
    hi = np.log([b for _, b in RANGES.values()])
    x = np.exp(rng.uniform(lo, hi, size=(n, len(RANGES))))
    return [{k: round4(v) for k, v in zip(RANGES, row)} for row in x]


def perturb(rng: np.random.Generator, parents: list[dict], n: int, sigma: float) -> list[dict]:
    out = []
    for k in range(n):
        p = parents[k % len(parents)]
        c = {key: float(v * math.exp(sigma * rng.standard_normal())) for key, v in p.items()}
        for key, (lo, hi) in RANGES.items():  # stay in the box (kd2 bound matters)
            c[key] = round4(min(max(c[key], lo), hi))
        out.append(c)
    return out


def robust_draws(rng: np.random.Generator) -> list[dict]:
    """ROBUST_DRAWS fixed rescalings of all gains, factors uniform in [0.9, 1.1]."""
    f = rng.uniform(1.0 - PERTURBATION, 1.0 + PERTURBATION, size=(ROBUST_DRAWS, len(RANGES)))
    return [dict(zip(RANGES, map(float, row))) for row in f]


def evaluate(pool, fn, items, chunksize: int = 16):
    return pool.map(fn, items, chunksize=chunksize) if pool else list(map(fn, items))


def fmt_candidate(c: dict) -> str:
    return " ".join(f"{k}={c[k]:<8.4g}" for k in RANGES)


def fmt_runs(runs: dict) -> str:
    parts = []
    for name, m in runs.items():
        parts.append(f"{name}: e={m['final_error']:.3g} T={m['max_abs_torque']:.3g} sw={m['stage_switches']}")
    return " | ".join(parts)


def log(quiet: bool, *args) -> None:
    if not quiet:
        print(*args, flush=True)


def search(samples: int, seed: int, jobs: int, quiet: bool) -> tuple[list, list, list]:
    rng = np.random.default_rng(seed)
    draws = robust_draws(rng)
    pool = Pool(jobs) if jobs > 1 else None
    try:
        t0 = time.perf_counter()
        coarse = evaluate(pool, _score_job, sample_box(rng, samples))
        coarse.sort(key=lambda r: r[0])
        finite = sum(math.isfinite(j) for j, _, _ in coarse)
        log(quiet, f"coarse search: {samples} candidates, {finite} without divergence, best J "
                   f"{coarse[0][0]:.4g} ({time.perf_counter() - t0:.1f} s)")
        # refinement, ranked by J_rob; the coarse best are re-scored with J_rob first
        t0 = time.perf_counter()
        seeds = [c for j, c, _ in coarse[:2 * REFINE_PARENTS] if math.isfinite(j)]
        results = evaluate(pool, _robust_job, [(c, draws) for c in seeds], chunksize=1)
        log(quiet, f"robust re-score of the {len(seeds)} best coarse candidates ({time.perf_counter() - t0:.1f} s)")
        refine_n = max(REFINE_PARENTS, samples // 15)
        for sigma in REFINE_SIGMAS:
            t0 = time.perf_counter()
            results.sort(key=lambda r: (r[0], r[3]))
            parents = [c for j, c, _, _ in results[:REFINE_PARENTS] if math.isfinite(j)]
            if not parents:
                break
            batch = [(c, draws) for c in perturb(rng, parents, refine_n, sigma)]
            results += evaluate(pool, _robust_job, batch, chunksize=4)
            log(quiet, f"refine sigma={sigma}: {refine_n} candidates, best J_rob so far "
                       f"{min(r[0] for r in results):.4g} ({time.perf_counter() - t0:.1f} s)")
        results.sort(key=lambda r: (r[0], r[3]))
        t0 = time.perf_counter()
        finalists, seen = [], set()
        for j, c, _, _ in results:
            key = tuple(c.values())
            if math.isfinite(j) and key not in seen:
                seen.add(key)
                finalists.append(c)
            if len(finalists) == FINALISTS:
                break
        final = evaluate(pool, _final_job, [(c, draws) for c in finalists], chunksize=1)
        final.sort(key=lambda r: (r[0], r[1]))
        log(quiet, f"finalists: {len(finalists)} checked on 60 s tracking and +-{PERTURBATION:.0%} gains "
                   f"({time.perf_counter() - t0:.1f} s)")
        t0 = time.perf_counter()
        pd = evaluate(pool, _pd_job, [(kp, kd) for kp in PD_KP for kd in PD_KD])
        pd.sort(key=lambda r: r[0])
        log(quiet, f"PD baseline: {len(pd)} (pd_kp, pd_kd) pairs ({time.perf_counter() - t0:.1f} s)")
    finally:
        if pool:
            pool.close()
            pool.join()
    return results, final, pd


# ------------------------------------------------------------- report


CASES = (("regulation q_d=1, 20 s", REGULATION, 20.0), ("tracking cos, 20 s", TRACKING, 20.0),
         ("tracking cos, 60 s", TRACKING, 60.0))


def final_table(gains: dict) -> list[tuple]:
    rows = []
    for label, controller, switching in (("adaptive literal", "adaptive", "literal"),
                                         ("adaptive hysteresis", "adaptive", "hysteresis"),
                                         ("known", "known", "literal"), ("pd_gravity", "pd_gravity", "literal")):
        for case, ref, t_end in CASES:
            rows.append((label, case, run(ref, gains, controller, t_end, switching)))
    return rows


def print_final(rows: list[tuple]) -> None:
    print(f"{'controller':<20} {'case':<24} {'final_err':>10} {'itae':>9} {'rms':>8} {'max|tau|':>9} "
          f"{'max defl':>9} {'switches':>8} {'t1/t2 [s]':>13} {'P^/P max':>8} {'K^/K max':>8} {'div':>4}")
    for label, case, m in rows:
        tis = m.get("time_in_stage", {"1": 0.0, "2": 0.0})
        adaptive = label.startswith("adaptive")  # the other controllers do not estimate
        ratios = (f"{m['P_ratio']:>8.3f} {m['K_ratio']:>8.3f}" if adaptive else f"{'-':>8} {'-':>8}")
        print(f"{label:<20} {case:<24} {m['final_error']:>10.3e} {m['itae']:>9.4g} {m['rms_error']:>8.4f} "
              f"{m['max_abs_torque']:>9.3f} {m['max_deflection']:>9.4f} {m['stage_switches']:>8d} "
              f"{tis['1']:>6.2f}/{tis['2']:<6.2f} {ratios} {'yes' if m['diverged'] else 'no':>4}")


def check_targets(rows: list[tuple]) -> list[str]:
    get = {(label, case): m for label, case, m in rows}
    a = [get[("adaptive literal", c)] for c, _, _ in CASES]
    pd_trk = get[("pd_gravity", CASES[1][0])]["final_error"]
    known_reg = get[("known", CASES[0][0])]["final_error"]
    checks = [
        (f"adaptive regulation final error < {TARGET_REG:g}", a[0]["final_error"] < TARGET_REG),
        (f"adaptive tracking final error (20 s) < {TARGET_TRK20:g}", a[1]["final_error"] < TARGET_TRK20),
        (f"adaptive tracking final error (60 s) < {TARGET_TRK60:g}", a[2]["final_error"] < TARGET_TRK60),
        ("adaptive tracking (20 s) better than the PD baseline", a[1]["final_error"] < pd_trk),
        (f"adaptive max |tau| <= {TORQUE_LIMIT:g} N m", max(m["max_abs_torque"] for m in a) <= TORQUE_LIMIT),
        ("adaptive: no divergence", not any(m["diverged"] for m in a)),
        (f"adaptive estimates within {ESTIMATE_LIMIT:g}x", max(max(m["P_ratio"], m["K_ratio"]) for m in a)
         <= ESTIMATE_LIMIT),
        ("known-parameter regulation final error < 5e-3", known_reg < 5e-3),
    ]
    return [f"  [{'ok' if ok else 'FAIL'}] {text}" for text, ok in checks]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=3000, help="coarse random candidates (default 3000)")
    ap.add_argument("--seed", type=int, default=20240601, help="numpy default_rng seed (default 20240601)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--quiet", action="store_true", help="only the final tables")
    args = ap.parse_args(argv)

    start = time.perf_counter()
    pkg = load_package(PACKAGE)
    print(f"single_link gain search: seed={args.seed}, samples={args.samples}, jobs={args.jobs}")
    print(f"true P {dict(zip(pkg.BASE_PARAMETER_NAMES, np.round(pkg.BASE_PARAMETER_VALUES, 6)))}, "
          f"K {list(pkg.STIFFNESS)}; Ts={TS}, eps={EPS}, mu=[-1, 1], P^(0)=0.5 P, K^(0)=1.5 K")
    run(REGULATION, {}, "adaptive")  # compile (or load) the cached C chunk functions before forking
    for controller in ("known", "pd_gravity"):
        run(REGULATION, {}, controller)
    run(REGULATION, {}, "adaptive", switching="hysteresis")

    results, final, pd = search(args.samples, args.seed, args.jobs, args.quiet)

    if not args.quiet:
        print("\nbest candidates of the refinement (J_rob, nominal J; < 1: regulation and 20 s tracking targets met):")
        for j, c, runs, j0 in results[:10]:
            print(f"  J_rob={j:<7.4g} J={j0:<7.4g} {fmt_candidate(c)}  {fmt_runs(runs)}")
    print("\nfinalists (J with the 60 s run; worst J over the draws and one-at-a-time +-10 % gain changes):")
    for worst, j0, c, runs in final:
        print(f"  worst={worst:<7.4g} J={j0:<7.4g} {fmt_candidate(c)}  {fmt_runs(runs)}")
    worst, j0, best, _ = final[0]
    _, kp, kd, pd_reg, pd_trk = pd[0]
    if not args.quiet:
        print("\nPD baseline, best (pd_kp, pd_kd) with max |tau| <= 50:")
        for e, kp_, kd_, reg_, trk_ in pd[:5]:
            print(f"  pd_kp={kp_:<8.4g} pd_kd={kd_:<8.4g} tracking e={e:.4g} "
                  f"T={max(reg_['max_abs_torque'], trk_['max_abs_torque']):.4g} regulation e={reg_['final_error']:.3g}")

    gains = gains_of(best) | {"pd_kp": kp, "pd_kd": kd}
    print("\nchosen gains (as stored in robots/single_link.toml):")
    rounded = {k: ([round4(x) for x in v] if isinstance(v, list) else round4(v)) for k, v in gains.items()}
    for k, v in rounded.items():
        print(f"  {k} = {v}")
    print(f"  (kd2 Ts / J_m = {rounded['kd2'] * TS / pkg.MOTOR_INERTIA[0]:.3f})")
    print("\nfinal metrics with the chosen gains:")
    rows = final_table(rounded)
    print_final(rows)
    for label, case, m in rows:
        if label.startswith("adaptive") and "P_final" in m:
            print(f"  {label:<20} {case:<24} final P^ = {np.round(m['P_final'], 4).tolist()} "
                  f"(true {np.round(pkg.BASE_PARAMETER_VALUES, 4).tolist()}), K_l^, K_m^ = "
                  f"{np.round(m['K_final'], 4).tolist()} (true {pkg.STIFFNESS[0]:g})")
    print("\ntargets:")
    print("\n".join(check_targets(rows)))
    print(f"\ntotal time {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
