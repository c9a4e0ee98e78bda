"""Identification of an arm from messy synthetic logs of its generated plant: accuracy and time; prints Markdown.

For each robot: an exciting trajectory (`excite.optimise`, seeds 0 and 1: fit and validation), the
package's plant along it at 1 kHz, logged with the default `synthetic.Mess` (6 % duplicated rows, 5 %
skipped ticks, +-0.15 ms stamp jitter, offsets up to 0.4 N m shared by both logs, 0.3 N m torque
noise, 1e-5 rad encoder noise, 3 ms velocity delay), then `identify` on the fit log with the other
as validation.  Columns: rows x joints of the fit log, the time of each stage (on the decimated
samples), how many base parameters are well excited (relative std < 1 %) and the worst relative
error among them, the worst error of K among the joints where its relative std is below 0.25 %
(every joint's K on stderr), the validation RMS of both fits, and W + weighted least squares
on every grid sample without decimation (the < 5 s target at 20,000 x 7 in its worst case).

    python bench/identification.py [--robots planar_2r panda] [--duration 20] [--iterations 40] [--keep DIR]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from flexjoint_gen.description import load_robot  # noqa: E402
from flexjoint_gen.identification import excite, synthetic  # noqa: E402
from flexjoint_gen.identification.identify import identify  # noqa: E402
from flexjoint_gen.identification.least_squares import fit  # noqa: E402
from flexjoint_gen.identification.log import read_log  # noqa: E402
from flexjoint_gen.identification.observation import Observation, derive_model  # noqa: E402
from flexjoint_gen.identification.signals import prepare  # noqa: E402
from flexjoint_gen.runtime.package import load_package  # noqa: E402


def motion(name, obs, settings):
    coefficients, info = excite.optimise(obs, settings)
    middle, _ = excite.joint_ranges(obs)
    t, q, dq, ddq = excite.trajectory_rows(coefficients, settings, middle, 1e-3)
    pkg = load_package(ROOT / "generated" / name)
    flex = {"K": pkg.STIFFNESS, "Dm": pkg.MOTOR_INERTIA, "Bm": pkg.MOTOR_DAMPING}
    return synthetic.simulate_plant(pkg.functions()[f"{name}_plant"], obs, pkg.BASE_PARAMETER_VALUES, flex,
                                    t, q, dq, ddq), info, pkg


def least_squares_on_every_sample(obs, log_path) -> tuple[int, float]:
    """(samples, seconds) of W and weighted least squares on every grid sample (no decimation)."""
    signals = prepare(read_log(log_path, tuple(j.name for j in obs.model.robot.joints)), decimate=False)
    start = time.perf_counter()
    fit(obs.matrix(signals["q"], signals["dq"], signals["ddq"]), signals["tau"], obs.names)
    return len(signals.t), time.perf_counter() - start


def row(name: str, args, folder: Path) -> str:
    robot = load_robot(ROOT / "robots" / f"{name}.toml")
    obs = Observation(derive_model(robot))
    logs, offsets, fit_rows = [], None, 0
    for seed in (0, 1):
        settings = excite.Excitation(duration=args.duration, iterations=args.iterations, seed=seed)
        start = time.perf_counter()
        plant_motion, info, pkg = motion(name, obs, settings)
        print(f"  {name} seed {seed}: excite + plant {time.perf_counter() - start:.1f} s, "
              f"condition number {info['condition_number']:.3g}", file=sys.stderr)
        header, rows, offsets = synthetic.messy_log(plant_motion, tuple(pkg.JOINT_NAMES),
                                                    np.random.default_rng(10 + seed), offsets=offsets)
        logs.append(folder / f"{name}_{seed}.csv")
        fit_rows = fit_rows if seed else len(rows)
        synthetic.write_csv(logs[-1], header, rows)
    result = identify(robot, logs[0], logs[1], observation=obs)
    truth = obs.description_values()
    truth[-obs.n:] = offsets
    ls = result.least_squares
    well = np.flatnonzero(ls.relative_std < 0.01)
    worst = float(np.max(np.abs(ls.values[well] - truth[well]) / np.abs(truth[well]))) if well.size else float("nan")
    k_error = np.abs(result.motor.stiffness / pkg.STIFFNESS - 1)
    k_rel_std = result.motor.stiffness_std / result.motor.stiffness
    print(f"  {name} K per joint: " + ", ".join(f"{100 * e:.2f} % (std {100 * s:.2f} %)"
                                                for e, s in zip(k_error, k_rel_std)), file=sys.stderr)
    k_well = k_rel_std < 0.0025
    k_error = float(np.max(k_error[k_well])) if k_well.any() else float("nan")
    full = least_squares_on_every_sample(obs, logs[0])
    val = result.errors["validation"]
    t = result.timings
    return (f"| {name} | {fit_rows} x {obs.n} | {t['signals']:.2f} | {t['regressor']:.2f} "
            f"| {t['least_squares']:.2f} "
            f"| {t['consistent']:.2f} | {well.size}/{len(ls.names)} | {100 * worst:.2f} % "
            f"| {100 * k_error:.3f} % "
            f"| {val['least_squares']['rms']:.4f} | {val['consistent']['rms']:.4f} "
            f"| {result.consistent.solver_status} | {full[0]} x {obs.n}: {full[1]:.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["planar_2r", "panda"])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--iterations", type=int, default=40)
    parser.add_argument("--keep", metavar="DIR", help="keep the logs there (default: a temporary folder)")
    args = parser.parse_args()
    print("| robot | log rows x joints | signals s | W s | least squares s | consistent s | well excited "
          "| worst well-excited error | worst K error (std < 0.25 %) | validation RMS LS (N m) | consistent (N m) "
          "| solver | W + least squares on every sample, s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(args.keep) if args.keep else Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        for name in args.robots:
            print(row(name, args, folder), flush=True)


if __name__ == "__main__":
    main()
