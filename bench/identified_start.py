"""Adaptive control started from identified estimates vs from the description's values, in the real-arm gauntlet.

The true arm differs from its description as the gauntlet makes it differ (sweeps/gauntlet_*.toml,
docs/real-arm.md): realistic sensors and timing, the description's Coulomb friction, and an unknown
payload at the hand (fixed here: PAYLOAD kg per robot, inside the gauntlet's range).  Per robot:

1. two exciting trajectories (`excite.optimise`, seeds 0 and 1), the TRUE arm's plant (the description's
   base parameters plus the payload's, `runtime.simulate.true_plant`) driven along each at 1 kHz and
   logged with the default `synthetic.Mess` (duplicates, skipped ticks, jitter, offsets, 0.3 N m noise,
   velocity delay): a fit log and a held-out log;
2. `identify` (the consistent fit) -> identified.json;
3. the description's default controller on the gauntlet's references (sines, point-to-point), 10 s,
   realistic conditions, the payload, from three starts of P^(0), K^(0):
   "gauntlet"    the description's values with the gauntlet's +-30 % errors, one seeded draw per run,
   "description" the description's values exactly (what a user without logs knows),
   "identified"  the identified.json, mapped as `simulate --estimates` and `Controller(estimates=...)` do.

Convergence measure, fixed before measuring: e(t) = RMS over the joints of q_d - q; E(t) = RMS of e
over the trailing 0.5 s window; T(theta) = the first time after which E stays below theta until the
end of the run ("never" when the last window is not below; "> run" in the speed-up column: the
description start never gets there, the identified one does).  Per start the median of T over the
runs (--seeds noise seeds x 2 references); speed-up = median T of a description start / median T
of the identified start, at theta = 1e-2, 3e-3 and 1e-3 rad.  Beside it: median RMS
error over the run and the relative error of P^ (||P^ - P_true|| / ||P_true||) at t = 0 and t_end.

    python bench/identified_start.py [--robots panda scara_rrpr] [--seeds 3] [--iterations 10] [--keep DIR]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from flexjoint_gen.controllers import default_controller  # noqa: E402
from flexjoint_gen.description import load_robot  # noqa: E402
from flexjoint_gen.estimates import load_estimates  # noqa: E402
from flexjoint_gen.identification import excite, synthetic  # noqa: E402
from flexjoint_gen.identification.identify import identify  # noqa: E402
from flexjoint_gen.identification.observation import Observation, derive_model  # noqa: E402
from flexjoint_gen.identification.outputs import write_outputs  # noqa: E402
from flexjoint_gen.runtime.cases import case_reference  # noqa: E402
from flexjoint_gen.runtime.package import load_package  # noqa: E402
from flexjoint_gen.runtime.simulate import SimulationDiverged, condition_profile, simulate, true_plant  # noqa: E402

PAYLOAD = {"panda": 1.5, "scara_rrpr": 0.4, "planar_2r": 0.5}  # kg at the hand (gauntlet: 0-2, 0-0.5 kg)
REFERENCES = ("sines", "point_to_point")
THRESHOLDS = (1e-2, 3e-3, 1e-3)  # rad
WINDOW = 0.5  # s
T_END = 10.0
ESTIMATE_ERROR = 0.3  # the gauntlet's +-30 %


def true_arm(pkg, payload: float) -> dict:
    """P and K of the arm the logs come from and the controller meets (the gauntlet's realistic profile)."""
    return true_plant(pkg, {"K": np.asarray(pkg.STIFFNESS, dtype=float)}, condition_profile(pkg, "realistic"),
                      payload)


def identified_file(name: str, pkg, truth: dict, args, folder: Path) -> tuple[Path, float]:
    """identified.json from messy logs of the true arm along two exciting trajectories; (path, seconds)."""
    start = time.perf_counter()
    robot = load_robot(ROOT / "robots" / f"{name}.toml")
    obs = Observation(derive_model(robot))
    flex = {"K": truth["K"], "Dm": pkg.MOTOR_INERTIA, "Bm": pkg.MOTOR_DAMPING}
    logs, offsets = [], None
    for seed in (0, 1):
        settings = excite.Excitation(duration=args.duration, iterations=args.iterations, seed=seed)
        coefficients, _ = excite.optimise(obs, settings)
        middle, _ = excite.joint_ranges(obs)
        motion = synthetic.simulate_plant(pkg.functions()[f"{name}_plant"], obs, truth["P"], flex,
                                          *excite.trajectory_rows(coefficients, settings, middle, 1e-3))
        header, rows, offsets = synthetic.messy_log(motion, tuple(pkg.JOINT_NAMES), np.random.default_rng(10 + seed),
                                                    offsets=offsets)
        logs.append(folder / f"{name}_{seed}.csv")
        synthetic.write_csv(logs[-1], header, rows)
    result = identify(robot, logs[0], logs[1], observation=obs)
    write_outputs(result, folder / name, logs[0].name)
    return folder / name / "identified.json", time.perf_counter() - start


def starts(pkg, identified: Path, seed: int) -> dict[str, dict]:
    """The three initial estimates (module docstring); the gauntlet's draw is seeded per run."""
    p, k = np.asarray(pkg.BASE_PARAMETER_VALUES, dtype=float), np.asarray(pkg.STIFFNESS, dtype=float)
    error = np.random.default_rng([20261219, seed]).uniform(-ESTIMATE_ERROR, ESTIMATE_ERROR, p.size + k.size)
    return {"gauntlet": {"P": ((1 + error[:p.size]) * p).tolist(), "K": ((1 + error[p.size:]) * k).tolist()},
            "description": {"P": p.tolist(), "K": k.tolist()},
            "identified": load_estimates(identified, pkg.BASE_PARAMETER_NAMES, pkg.N_JOINTS)}


def windowed_rms(res) -> np.ndarray:
    """E(t): RMS over joints and over the trailing WINDOW of q_d - q (shorter windows at the start)."""
    e2 = np.mean((res.qd - res.q) ** 2, axis=1)
    width = max(1, int(round(WINDOW / res.Ts)))
    total = np.concatenate([[0.0], np.cumsum(e2)])
    k = np.arange(1, e2.size + 1)
    lo = np.maximum(0, k - width)
    return np.sqrt((total[k] - total[lo]) / (k - lo))


def settling_time(t: np.ndarray, windowed: np.ndarray, threshold: float) -> float:
    """First time after which the windowed RMS stays below threshold; inf if its last value is not below."""
    above = np.flatnonzero(~(windowed < threshold))
    if above.size == 0:
        return float(t[0])
    return float("inf") if above[-1] == t.size - 1 else float(t[above[-1] + 1])


def run(pkg, controller: str, case: str, initial: dict, payload: float, truth: dict, seed: int) -> dict:
    ref = case_reference(pkg, case, T_END)
    try:
        res = simulate(pkg, ref, controller, initial_estimates=initial, t_end=T_END, conditions="realistic",
                       payload=payload, plant={"K": truth["K"]}, seed=seed, progress=False)
    except SimulationDiverged as exc:
        res = exc.result
    windowed = windowed_rms(res)
    p_true = truth["P"]
    p_error = np.linalg.norm(res.P_hat - p_true, axis=1) / np.linalg.norm(p_true)
    return {"T": [settling_time(res.t, windowed, th) for th in THRESHOLDS], "rms": float(res.metrics["rms_error"]),
            "p0": float(np.linalg.norm(np.asarray(initial["P"]) - p_true) / np.linalg.norm(p_true)),
            "p_end": float(p_error[-1]), "diverged": bool(res.diverged)}


def seconds(value: float) -> str:
    return "never" if not np.isfinite(value) else f"{value:.2f}"


def robot_rows(name: str, args, folder: Path) -> list[str]:
    pkg = load_package(ROOT / "generated" / name)
    payload = PAYLOAD[name]
    truth = true_arm(pkg, payload)
    path, spent = identified_file(name, pkg, truth, args, folder)
    controller = default_controller(pkg.MODEL["controller"]["table"])
    print(f"  {name}: identified from the true arm's logs in {spent:.0f} s -> {path}", file=sys.stderr)
    runs: dict[str, list[dict]] = {"gauntlet": [], "description": [], "identified": []}
    for seed in range(args.seeds):
        for case in REFERENCES:
            for start, initial in starts(pkg, path, seed).items():
                runs[start].append(run(pkg, controller, case, initial, payload, truth, seed))
        print(f"  {name}: seed {seed} done", file=sys.stderr)
    median = {s: [float(np.median([r["T"][i] for r in rs])) for i in range(len(THRESHOLDS))] for s, rs in runs.items()}
    rows = []
    for start, results in runs.items():
        ratio = " | ".join("-" if start == "identified" else _ratio(median[start][i], median["identified"][i])
                           for i in range(len(THRESHOLDS)))
        rows.append(f"| {name} ({controller}, {payload:g} kg) | {start} | {len(results)} "
                    f"| {' | '.join(seconds(v) for v in median[start])} | {ratio} "
                    f"| {np.median([r['rms'] for r in results]):.2e} "
                    f"| {np.median([r['p0'] for r in results]):.3f} -> {np.median([r['p_end'] for r in results]):.3f} "
                    f"| {sum(r['diverged'] for r in results)} |")
    return rows


def _ratio(slow: float, fast: float) -> str:
    """T(description start) / T(identified); "-" when neither or both are below from the start."""
    if not np.isfinite(slow):
        return "> run" if np.isfinite(fast) else "-"
    if fast == 0:
        return "-" if slow == 0 else "> 1 sample"
    return f"{slow / fast:.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["panda", "scara_rrpr"])
    parser.add_argument("--seeds", type=int, default=3, help="noise seeds (and gauntlet draws) per reference")
    parser.add_argument("--duration", type=float, default=20.0, help="s of each exciting trajectory")
    parser.add_argument("--iterations", type=int, default=10, help="excite's optimiser iterations")
    parser.add_argument("--keep", metavar="DIR", help="keep the logs and identified.json there")
    args = parser.parse_args()
    print(f"command: python bench/identified_start.py {' '.join(sys.argv[1:])}")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, load {os.getloadavg()[0]:.2f}")
    labels = " | ".join(f"T({th:g} rad) s" for th in THRESHOLDS)
    speedups = " | ".join(f"speed-up at {th:g}" for th in THRESHOLDS)
    print(f"| robot (controller, payload) | start | runs | {labels} | {speedups} | median RMS (rad) "
          f"| P^ rel. error t=0 -> t_end | diverged |")
    print("|---|---|---|" + "---|" * (2 * len(THRESHOLDS)) + "---|---|---|")
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(args.keep) if args.keep else Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        for name in args.robots:
            for line in robot_rows(name, args, folder):
                print(line, flush=True)


if __name__ == "__main__":
    main()
