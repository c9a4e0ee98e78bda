"""Gain search for the multi-joint robots: the planar 2R arm and the Franka Panda (the paper's eqs 7-41).

The paper tunes only its single link (bench/tune_single_link.py). This script finds one gain set per
multi-joint robot, stored in the `[controller]` table at the end of robots/<robot>.toml, for
two cases of flexjoint_gen.runtime.cases.reference:
    point_to_point  septic rest-to-rest move 0 -> 0.5 rad on every joint over the first half of the run
    sines           a sum of two sines per joint (starts at q_d(0) = 0 with q_d'(0) != 0)
run for t_end = 10 s / 20 s (planar_2r) and 8 s / 10 s (panda).

What is searched (the same dimensionless parametrisation for both robots)
    kv1, kv2    [1/s]       the same on every joint
    kd1, kD     [1/s]       joint gain = value * I_i, I_i = D_ii(0) + J_m,i (link + reflected motor inertia)
    a2          [-]         kd2_i = a2 * J_m,i / Ts: a2 is the sampled motor loop's kd2 Ts / J_m (< 2 needed)
    gP, lam     [-]         gamma_P,i = gP * w_i, lambda_i = lam * w_i with w_i = max(|P^(0)_i|, 0.1 max|P^(0)|)
                            normalised to mean 1 (P^(0) = 0.5 P is what the controller knows)
    gk          [-]         gamma on K_l^ and K_m^: gk * K^(0)_i (K^(0) = 1.5 K)
    Every number is rounded to 4 significant digits, and so is every per-joint gain handed to simulate(),
    so the stored gains are exactly the evaluated ones.

    planar_2r   1. coarse log-uniform random search over `PLANAR.box` (numpy default_rng(seed));
                2. refinement: log-normal perturbations of the best candidates (`REFINE_SIGMAS`), ranked by
                   the robust objective J_rob = max of J at the candidate and at `ROBUST_DRAWS` fixed random
                   rescalings of all its numbers by factors in [0.9, 1.1] (the same draws for every
                   candidate): the literal switching rule chatters, and a nominally good point can be fragile;
                3. the finalists are re-scored with every searched number scaled by 0.9 and 1.1 in turn;
                   the chosen set has the best worst case over those and the draws, and meets the torque
                   limit at its nominal gains.
    panda       each simulate() is ~100x slower and the controller is fragile, so only a structured set:
                a grid over (a2, kv1, kv2) around the planar's dimensionless optimum (`PANDA_NOMINAL`)
                plus `--samples` log-uniform draws from `PANDA.box`. Runs that diverge are ranked by how
                long they survive (min over both cases of t_div / t_end), runs that do not by J. If any
                candidate survives, the best `finalists` (3) within the torque limit go straight to step 3
                of the planar search (no refinement) and the best worst case is stored.
    pd_gravity  the PD-with-gravity baseline gets its own grid over (pd_kp, b) with pd_kd_i = b J_m,i / Ts:
                smallest max(final errors) with max |tau| <= the torque limit and no divergence.

Objective (smaller is better; < 1 means the error target is met)
    J = max(e_p2p, e_sines) / 1e-2 * (1 + 10 max(0, T / T_max - 1) + 10 max(0, B / 10 - 1))
    e_*     final_error (max over joints of mean |e| over the last 2 s)
    T       max |tau| over both runs; T_max = 50 N m (planar_2r), 300 N m (panda)
    B       max over time of |P^_i| / max(|P_i|, 0.1 max|P|) and K^ / K (estimates within 10x)
    a run that diverges (SimulationDiverged) scores infinity.

Settings (never searched): --Ts (default 0.01 s, the paper's) and --eps (the stage threshold on ||s_m||^2,
default 0.1; it is a sum over the n joints, so a 7-joint arm may want another value) are options; fixed are
mu_min = -1, mu_max = 1, literal switching, P^(0) = 0.5 P, K^(0) = 1.5 K, J_m and B_m known, rest start,
default RK4 substeps, compiled engine. The printed [controller] table stores Ts and eps. The final table
adds the hysteresis switching rule (eps_hi = 2 eps) for the adaptive controller, for information; the
known-parameter controller uses the same gains and eps.

Seed: numpy.random.default_rng(--seed), default 20240601 (the stored tables); --jobs worker processes
(default 2) do not change the result. Defaults: --samples 3000 (planar_2r, about 2 min on 2 cores),
40 (panda, plus the 27-point grid: about 35 s once the C chunk functions are cached, each of the four
(controller, switching) pairs compiles once for ~15-40 s otherwise).

Results (the printed Markdown table has the details): on planar_2r (defaults) the adaptive controller
keeps both final errors below 6e-3 rad with max |tau| < 45 N m. On the panda at the default Ts = 0.01 s
every candidate of the adaptive and the known-parameter controller diverges within a second: the spring
modes reach 780 rad/s, above pi / Ts = 314 rad/s. At Ts = 0.001 s (1 kHz, as the real robot) with
eps = 0.03 (the stored robots/panda.toml table; eps = 0.1 and 0.01 were worse, docs/panda_notes.md) the
adaptive controller ends at 1.9e-3 rad (point_to_point) and 1.7e-3 rad (sines) with max |tau| 114 N m,
and keeps J < 0.21 under every +-10 % change; 3-5 min on 2 cores (ten times the samples of Ts = 0.01).

    python bench/tune_multijoint.py --robot planar_2r [--samples N] [--seed S] [--jobs J] [--quiet]
    python bench/tune_multijoint.py --robot panda --Ts 0.001 --eps 0.03 [--samples N] [--seed S] [--jobs J]
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from dataclasses import dataclass
from multiprocessing import Pool
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from tune_single_link import evaluate, log, round4, worst_perturbed  # noqa: E402

from flexjoint_gen.runtime.cases import reference  # noqa: E402
from flexjoint_gen.runtime.package import load_package  # noqa: E402
from flexjoint_gen.runtime.simulate import SimulationDiverged, simulate  # noqa: E402

# settings: Ts and eps are set by --Ts / --eps in main() (before the worker pool forks); the rest is fixed
TS, EPS = 0.01, 0.1
INITIAL_ESTIMATES = {"P_scale": 0.5, "K_scale": 1.5}
TARGET, ESTIMATE_LIMIT = 1e-2, 10.0
KEYS = ("kv1", "kv2", "kd1", "a2", "kD", "gP", "gk", "lam")
REFINE_SIGMAS = (0.3, 0.15, 0.07)
REFINE_PARENTS = 8
ROBUST_DRAWS = 4
PERTURBATION = 0.1


@dataclass(frozen=True)
class RobotSetup:
    package: str
    t_p2p: float
    t_sines: float
    torque_limit: float
    samples: int  # default --samples
    finalists: int  # candidates re-scored at the robust draws and the one-at-a-time +-10 % changes
    box: dict
    pd_kp: tuple
    pd_b: tuple


PLANAR = RobotSetup(
    package="planar_2r", t_p2p=10.0, t_sines=20.0, torque_limit=50.0, samples=3000, finalists=6,
    box={"kv1": (2.0, 40.0), "kv2": (5.0, 80.0), "kd1": (0.005, 5.0), "a2": (0.6, 1.6), "kD": (0.05, 50.0),
         "gP": (1e-4, 1.0), "gk": (1e-7, 1e-2), "lam": (1e-4, 10.0)},
    pd_kp=tuple(np.geomspace(5.0, 400.0, 16)), pd_b=tuple(np.geomspace(0.02, 1.8, 12)))
PANDA = RobotSetup(
    package="panda", t_p2p=8.0, t_sines=10.0, torque_limit=300.0, samples=40, finalists=3,
    box={"kv1": (0.01, 30.0), "kv2": (0.01, 300.0), "kd1": (1e-3, 10.0), "a2": (0.3, 1.95), "kD": (1e-3, 30.0),
         "gP": (1e-5, 1.0), "gk": (1e-8, 1e-3), "lam": (1e-5, 1.0)},
    pd_kp=(100.0, 200.0, 400.0, 800.0, 1600.0, 3200.0), pd_b=(0.025, 0.05, 0.1, 0.25, 0.7, 1.2))
ROBOTS = {"planar_2r": PLANAR, "panda": PANDA}
# the planar search's dimensionless optimum (seed 20240601), the centre of the panda's structured grid
PANDA_NOMINAL = {"kv1": 7.29, "kv2": 10.45, "kd1": 0.9758, "a2": 1.384, "kD": 1.277, "gP": 0.009508, "gk": 6.88e-07,
                 "lam": 0.02376}
PANDA_GRID = {"a2": (0.8, 1.4, 1.9), "kv1": (0.3, 3.0, 10.0), "kv2": (1.0, 10.0, 40.0)}


# ------------------------------------------------------------- the robot and one candidate


class Robot:
    """Package data the parametrisation needs, and the two references."""

    def __init__(self, setup: RobotSetup):
        self.setup = setup
        self.path = str(ROOT / "generated" / setup.package)
        pkg = load_package(self.path)
        self.pkg = pkg
        self.n, self.r = pkg.N_JOINTS, len(pkg.BASE_PARAMETER_NAMES)
        self.jm = np.asarray(pkg.MOTOR_INERTIA, dtype=float)
        self.k = np.asarray(pkg.STIFFNESS, dtype=float)
        self.p = np.asarray(pkg.BASE_PARAMETER_VALUES, dtype=float)
        d0 = np.array(pkg.functions()[f"{pkg.NAME}_inertia"](q=np.zeros(self.n), P=pkg.BASE_PARAMETER_VALUES)["D"])
        self.inertia = np.diag(d0) + self.jm
        p0 = INITIAL_ESTIMATES["P_scale"] * np.abs(self.p)
        w = np.maximum(p0, 0.1 * p0.max())
        self.p_weight = w / w.mean()
        self.k0 = INITIAL_ESTIMATES["K_scale"] * self.k
        self.p_floor = np.maximum(np.abs(self.p), 0.1 * np.abs(self.p).max())
        self.cases = {"point_to_point": (reference("point_to_point", self.n, setup.t_p2p, target=0.5), setup.t_p2p),
                      "sines": (reference("sines", self.n, setup.t_sines, amplitude=1.0), setup.t_sines)}

    def gains_of(self, c: dict) -> dict:
        """Candidate (the searched numbers) -> the per-joint `gains` of simulate(), 4 significant digits."""
        def vec(x):
            return [round4(v) for v in np.broadcast_to(x, (self.n,))]
        gamma = np.concatenate([c["gP"] * self.p_weight, c["gk"] * self.k0, c["gk"] * self.k0])
        return {"kv1": vec(c["kv1"]), "kv2": vec(c["kv2"]), "kd1": vec(c["kd1"] * self.inertia),
                "kd2": vec(c["a2"] * self.jm / TS), "kD": vec(c["kD"] * self.inertia),
                "gamma": [round4(v) for v in gamma], "lambda": [round4(v) for v in c["lam"] * self.p_weight]}


ROBOT: Robot | None = None  # set in main() before the worker pool forks


def run(case: str, gains: dict, controller: str = "adaptive", switching: str = "literal") -> dict:
    """One simulation's metrics plus the estimate bound B and t_div; a divergence is caught and flagged."""
    ref, t_end = ROBOT.cases[case]
    try:
        res = simulate(ROBOT.path, ref, controller=controller, gains=gains, initial_estimates=INITIAL_ESTIMATES,
                       t_end=t_end, Ts=TS, switching=switching, eps=EPS, engine="compiled", progress=False)
    except SimulationDiverged as exc:
        res = exc.result
    m = dict(res.metrics)
    m["diverged"] = bool(res.diverged)
    m["survival"] = (m.get("t_end", 0.0) / t_end) if m["diverged"] else 1.0
    m["bound"] = math.inf
    if res.nsamples:
        m["bound"] = float(max(np.max(np.abs(res.P_hat) / ROBOT.p_floor), np.max(res.Kl_hat / ROBOT.k),
                               np.max(res.Km_hat / ROBOT.k)))
    return m


def score(c: dict) -> tuple[float, float, dict]:
    """(J, survival, runs) of the module docstring; both cases are always run (survival ranks the panda)."""
    g = ROBOT.gains_of(c)
    runs = {case: run(case, g) for case in ROBOT.cases}
    survival = min(m["survival"] for m in runs.values())
    if any(m["diverged"] for m in runs.values()):
        return math.inf, survival, runs
    torque = max(m["max_abs_torque"] for m in runs.values())
    bound = max(m["bound"] for m in runs.values())
    err = max(m["final_error"] for m in runs.values())
    pen = (1.0 + 10.0 * max(0.0, torque / ROBOT.setup.torque_limit - 1.0)
           + 10.0 * max(0.0, bound / ESTIMATE_LIMIT - 1.0))
    return err / TARGET * pen, survival, runs


def _score_job(c: dict) -> tuple[float, float, dict, dict]:
    j, surv, runs = score(c)
    return j, surv, c, runs


def rank_key(item) -> tuple:
    """(J, -survival) for plain scores; (J_rob, J) for the refinement's (J_rob, -J) items."""
    return (item[0], -item[1])


def scaled(c: dict, key: str, factor: float) -> dict:
    return {k: round4(v * factor) if k == key else v for k, v in c.items()}


def rescaled(c: dict, factors: dict) -> dict:
    return {k: round4(v * factors.get(k, 1.0)) for k, v in c.items()}


def robust_draws(rng: np.random.Generator) -> list[dict]:
    """ROBUST_DRAWS fixed rescalings of all numbers, factors uniform in [0.9, 1.1]."""
    f = rng.uniform(1.0 - PERTURBATION, 1.0 + PERTURBATION, size=(ROBUST_DRAWS, len(KEYS)))
    return [dict(zip(KEYS, map(float, row))) for row in f]


def worst_case(c: dict, perturbations: list[dict]) -> tuple[float, float, dict]:
    """(worst J over the candidate and its rescalings, nominal J, nominal runs); stops at the first inf."""
    j0, _, runs = score(c)
    return worst_perturbed(j0, (score(rescaled(c, f))[0] for f in perturbations)), j0, runs


def _robust_job(args: tuple[dict, list]) -> tuple[float, float, dict, dict]:
    """Refinement: J_rob over the fixed draws. Returns (J_rob, J, candidate, runs) (J takes the survival slot)."""
    c, draws = args
    worst, j0, runs = worst_case(c, draws)
    return worst, -j0, c, runs


def _final_job(args: tuple[dict, list]) -> tuple[float, float, dict, dict]:
    """Finalists: worst J over the draws and every number x0.9 and x1.1 in turn."""
    c, draws = args
    one_at_a_time = [{k: f} for k in KEYS for f in (1.0 - PERTURBATION, 1.0 + PERTURBATION)]
    worst, j0, runs = worst_case(c, draws + one_at_a_time)
    return worst, j0, c, runs


def _pd_job(kp_b: tuple[float, float]) -> tuple[float, float, float, dict]:
    kp, b = kp_b
    g = {"pd_kp": round4(kp), "pd_kd": [round4(b * jm / TS) for jm in ROBOT.jm]}
    runs = {case: run(case, g, "pd_gravity") for case in ROBOT.cases}
    torque = max(m["max_abs_torque"] for m in runs.values())
    ok = not any(m["diverged"] for m in runs.values()) and torque <= ROBOT.setup.torque_limit
    err = max(m["final_error"] for m in runs.values())
    return (err if ok else math.inf), kp, b, runs


# ------------------------------------------------------------- search


def sample_box(rng: np.random.Generator, box: dict, n: int) -> list[dict]:
    lo = np.log([box[k][0] for k in KEYS])
    hi = np.log([box[k][1] for k in KEYS])
    x = np.exp(rng.uniform(lo, hi, size=(n, len(KEYS))))
    return [{k: round4(v) for k, v in zip(KEYS, row)} for row in x]


def perturb(rng: np.random.Generator, parents: list[dict], box: dict, n: int, sigma: float) -> list[dict]:
    out = []
    for i in range(n):
        p = parents[i % len(parents)]
        c = {k: p[k] * math.exp(sigma * rng.standard_normal()) for k in KEYS}
        out.append({k: round4(min(max(c[k], box[k][0]), box[k][1])) for k in KEYS})
    return out


def panda_structured() -> list[dict]:
    keys = tuple(PANDA_GRID)
    return [{k: round4(v) for k, v in (PANDA_NOMINAL | dict(zip(keys, vals))).items()}
            for vals in itertools.product(*(PANDA_GRID[k] for k in keys))]


def fmt_candidate(c: dict) -> str:
    return " ".join(f"{k}={c[k]:<8.4g}" for k in KEYS)


def fmt_runs(runs: dict) -> str:
    parts = []
    for case, m in runs.items():
        tail = f" div@{m['t_end']:.2f}s" if m["diverged"] else ""
        parts.append(f"{case}: e={m['final_error']:.3g} T={m['max_abs_torque']:.3g} sw={m['stage_switches']}{tail}")
    return " | ".join(parts)


def search(robot_name: str, samples: int, seed: int, jobs: int, quiet: bool):
    setup = ROBOT.setup
    rng = np.random.default_rng(seed)
    pool = Pool(jobs) if jobs > 1 else None
    timings = {}
    try:
        t0 = time.perf_counter()
        if robot_name == "panda":
            candidates = panda_structured() + sample_box(rng, setup.box, samples)
        else:
            candidates = sample_box(rng, setup.box, samples)
        results = evaluate(pool, _score_job, candidates, chunksize=4 if robot_name == "panda" else 16)
        results.sort(key=rank_key)
        finite = sum(math.isfinite(r[0]) for r in results)
        timings["coarse"] = time.perf_counter() - t0
        log(quiet, f"coarse search: {len(candidates)} candidates, {finite} without divergence, best J "
                   f"{results[0][0]:.4g}, best survival {max(r[1] for r in results):.3f} ({timings['coarse']:.1f} s)")
        final = []
        if finite:
            draws = robust_draws(rng)
            if robot_name == "planar_2r":  # the panda goes straight from the coarse ranking (J) to the finalists
                t0 = time.perf_counter()
                # the coarse best are re-scored with J_rob first; in `results` the second slot is now -J
                seeds = [c for j, _, c, _ in results[:2 * REFINE_PARENTS] if math.isfinite(j)]
                results = evaluate(pool, _robust_job, [(c, draws) for c in seeds], chunksize=1)
                refine_n = max(REFINE_PARENTS, samples // 10)
                for sigma in REFINE_SIGMAS:
                    results.sort(key=rank_key)
                    parents = [c for j, _, c, _ in results[:REFINE_PARENTS] if math.isfinite(j)]
                    batch = [(c, draws) for c in perturb(rng, parents, setup.box, refine_n, sigma)]
                    results += evaluate(pool, _robust_job, batch, chunksize=4)
                    results.sort(key=rank_key)
                    log(quiet, f"refine sigma={sigma}: {refine_n} candidates, best J_rob {results[0][0]:.4g} "
                               f"(J {-results[0][1]:.4g})")
                timings["refine"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            finalists, seen = [], set()
            for j, _, c, runs in results:
                key = tuple(c.values())
                if math.isfinite(j) and key not in seen and \
                        max(m["max_abs_torque"] for m in runs.values()) <= setup.torque_limit:
                    seen.add(key)
                    finalists.append(c)
                if len(finalists) == setup.finalists:
                    break
            final = evaluate(pool, _final_job, [(c, draws) for c in finalists], chunksize=1)
            # the stored set must meet the torque limit at its nominal gains
            final.sort(key=lambda r: (max(m["max_abs_torque"] for m in r[3].values()) > setup.torque_limit,
                                      r[0], r[1]))
            timings["robust"] = time.perf_counter() - t0
            log(quiet, f"finalists: {len(finalists)} re-scored at the draws and every number x0.9 and x1.1 in turn "
                       f"({timings['robust']:.1f} s)")
        t0 = time.perf_counter()
        pd = evaluate(pool, _pd_job, list(itertools.product(setup.pd_kp, setup.pd_b)), chunksize=1)
        pd.sort(key=lambda r: r[0])
        timings["pd"] = time.perf_counter() - t0
        log(quiet, f"PD baseline: {len(pd)} (pd_kp, b) pairs ({timings['pd']:.1f} s)")
    finally:
        if pool:
            pool.close()
            pool.join()
    return results, final, pd, timings


# ------------------------------------------------------------- report


ROWS = (("adaptive", "adaptive", "literal"), ("known", "known", "literal"), ("pd_gravity", "pd_gravity", "literal"),
        ("adaptive (hysteresis)", "adaptive", "hysteresis"))


def final_table(gains: dict) -> list[tuple]:
    return [(label, case, run(case, gains, controller, switching))
            for label, controller, switching in ROWS for case in ROBOT.cases]


def markdown(rows: list[tuple]) -> str:
    head = ("| controller | case | final error [rad] | ITAE | RMS error [rad] | max abs tau [N m] | "
            "max deflection [rad] | stage switches | time in stage 1 [s] | diverged |")
    lines = [head, "|" + "---|" * 10]
    for label, case, m in rows:
        tis = m.get("time_in_stage", {"1": 0.0})["1"]
        div = f"yes, at {m['t_end']:.2f} s" if m["diverged"] else "no"
        stage = f"{m['stage_switches']}" if label != "pd_gravity" else "-"
        t1 = f"{tis:.2f}" if label != "pd_gravity" else "-"
        lines.append(f"| {label} | {case} | {m['final_error']:.3e} | {m['itae']:.4g} | {m['rms_error']:.3e} | "
                     f"{m['max_abs_torque']:.4g} | {m['max_deflection']:.3e} | {stage} | {t1} | {div} |")
    return "\n".join(lines)


def toml_list(values) -> str:
    return "[" + ", ".join(f"{v:.4g}" for v in values) + "]"


def toml_snippet(robot_name: str, args, gains: dict, note: str) -> str:
    g = gains
    jm = ROBOT.jm
    a2 = sorted({round(float(k * TS / j), 3) for k, j in zip(g["kd2"], jm)})
    lines = ["[controller]",
             f"# Gains chosen by bench/tune_multijoint.py --robot {robot_name} --Ts {TS:g} --eps {EPS:g} "
             f"--samples {args.samples} --seed {args.seed}: {note}",
             'known = ["motor_inertia", "motor_damping"]', 'switching = "literal"', f"Ts = {TS:g}", f"eps = {EPS:g}",
             "mu_min = -1.0", "mu_max = 1.0", "[controller.gains]"]
    for key in ("kv1", "kv2", "kd1", "kd2", "kD"):
        tail = f"   # kd2 Ts / J_m = {', '.join(map(str, a2))} (< 2 needed)" if key == "kd2" else ""
        lines.append(f"{key} = {toml_list(g[key])}{tail}")
    lines.append(f"gamma = {toml_list(g['gamma'])}   # [base parameters; K_l; K_m]")
    lines.append(f"lambda = {toml_list(g['lambda'])}")
    lines.append(f"pd_kp = {g['pd_kp']:.4g}                               # PD-with-gravity baseline")
    lines.append(f"pd_kd = {toml_list(g['pd_kd'])}   # = b J_m / Ts")
    lines += ["[controller.initial_estimates]", "P_scale = 0.5", "K_scale = 1.5"]
    return "\n".join(lines)


def main(argv=None) -> int:
    global ROBOT, TS, EPS
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", choices=sorted(ROBOTS), default="planar_2r")
    ap.add_argument("--samples", type=int, default=None,
                    help="random candidates (default 3000 for planar_2r, 40 for panda, which adds a 27-point grid)")
    ap.add_argument("--seed", type=int, default=20240601, help="numpy default_rng seed (default 20240601)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--Ts", type=float, default=TS, help=f"controller sampling time [s] (default {TS}, the paper's)")
    ap.add_argument("--eps", type=float, default=EPS, help=f"stage threshold on ||s_m||^2 (default {EPS})")
    ap.add_argument("--quiet", action="store_true", help="only the final tables")
    args = ap.parse_args(argv)
    TS, EPS = args.Ts, args.eps
    setup = ROBOTS[args.robot]
    if args.samples is None:
        args.samples = setup.samples

    start = time.perf_counter()
    ROBOT = Robot(setup)
    print(f"{args.robot} gain search: seed={args.seed}, samples={args.samples}, jobs={args.jobs}; Ts={TS}, "
          f"eps={EPS}, mu=[-1, 1], P^(0)=0.5 P, K^(0)=1.5 K; n={ROBOT.n}, r={ROBOT.r}")
    print(f"  K {ROBOT.k.tolist()}, J_m {ROBOT.jm.tolist()}, I = D_ii(0) + J_m {np.round(ROBOT.inertia, 4).tolist()}")
    t0 = time.perf_counter()  # compile (or load) the cached C chunk functions before forking
    for _, controller, switching in ROWS:
        run("point_to_point", {}, controller, switching)
    print(f"  compile/load of the chunk functions: {time.perf_counter() - t0:.1f} s")

    results, final, pd, timings = search(args.robot, args.samples, args.seed, args.jobs, args.quiet)

    if not args.quiet:
        if final and args.robot == "planar_2r":
            print("\nbest candidates of the refinement (J_rob, nominal J):")
            for j, neg_j0, c, runs in results[:10]:
                print(f"  J_rob={j:<8.4g} J={-neg_j0:<8.4g} {fmt_candidate(c)}  {fmt_runs(runs)}")
        else:
            print("\nbest candidates (J; survival = min over both cases of t_div / t_end):")
            for j, surv, c, runs in results[:10]:
                print(f"  J={j:<8.4g} surv={surv:<5.3f} {fmt_candidate(c)}  {fmt_runs(runs)}")
        if final:
            print("\nfinalists (worst J over the draws and the one-at-a-time +-10 % changes, nominal J):")
            for worst, j0, c, runs in final:
                print(f"  worst={worst:<8.4g} J={j0:<8.4g} {fmt_candidate(c)}  {fmt_runs(runs)}")
        print(f"\nPD baseline, best (pd_kp, b) with max |tau| <= {setup.torque_limit:g} (pd_kd = b J_m / Ts):")
        for e, kp, b, runs in pd[:5]:
            print(f"  pd_kp={kp:<8.4g} b={b:<6.4g} max e={e:.4g}  {fmt_runs(runs)}")

    if final:
        best = final[0][2]
        note = (f"minimise max(e_p2p, e_sines) (final errors) with max|tau| <= {setup.torque_limit:g} N m, "
                "estimates within 10x, robust to +-10 % changes")
    else:
        best = results[0][2]
        note = (f"NO candidate avoided divergence (adaptive and known diverge within ~1 s at Ts = {TS:g} s); "
                "stored: the longest-surviving set; the PD baseline is stable"
                if not math.isfinite(results[0][0]) else "best J of the structured set")
    gains = ROBOT.gains_of(best)
    _, kp, b, _ = pd[0]
    gains |= {"pd_kp": round4(kp), "pd_kd": [round4(b * jm / TS) for jm in ROBOT.jm]}
    print(f"\nchosen dimensionless numbers: {fmt_candidate(best)}; PD: pd_kp={round4(kp)}, b={round4(b)}")
    print(f"\n[controller] table for robots/{args.robot}.toml:\n")
    print(toml_snippet(args.robot, args, gains, note))
    t0 = time.perf_counter()
    rows = final_table(gains)
    timings["final table"] = time.perf_counter() - t0
    print(f"\nfinal metrics with the chosen gains ({args.robot}; point_to_point t_end = {setup.t_p2p:g} s, "
          f"sines t_end = {setup.t_sines:g} s):\n")
    print(markdown(rows))
    print("\nwall times: " + ", ".join(f"{k} {v:.1f} s" for k, v in timings.items())
          + f", total {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
