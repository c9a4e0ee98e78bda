"""`flexjoint-gen excite`: an exciting trajectory for identification, as a reference CSV (t, q_, dq_, ddq_)."""

from __future__ import annotations

import numpy as np

from ..description import load_robot
from ..errors import ConfigError
from ..identification import excite, synthetic
from .identify import say


def cmd_excite(args) -> int:
    from ..identification.observation import Observation, derive_model  # sympy: only when exciting

    robot = load_robot(args.robot)
    settings = excite.Excitation(args.duration, args.base_frequency, args.harmonics, args.ramp, args.max_velocity,
                                 args.max_acceleration, args.iterations, args.seed)
    settings.check()
    if not (0 < args.rate < np.inf and args.rate * settings.duration >= 1):
        raise ConfigError(f"excite: --rate: must be a finite number of Hz giving at least two samples over "
                          f"the {settings.duration:g} s, got {args.rate:g}")
    say(args.quiet, f"optimising an exciting trajectory for {robot.name} "
                     f"({settings.harmonics} harmonics of {settings.base_frequency:g} Hz, {settings.duration:g} s)")
    obs = Observation(derive_model(robot))
    coefficients, info = excite.optimise(obs, settings, None if args.quiet else lambda line: say(False, "  " + line))
    middle, _ = excite.joint_ranges(obs)
    t, q, dq, ddq = excite.trajectory_rows(coefficients, settings, middle, 1.0 / args.rate)
    names = [j.name for j in robot.joints]
    header = ["t"] + [f"{s}_{name}" for s in ("q", "dq", "ddq") for name in names]
    synthetic.write_csv(args.output, header, np.column_stack([t, q, dq, ddq]))
    say(args.quiet, f"wrote {args.output}: {len(t)} samples, condition number {info['condition_number_start']:.4g} "
                     f"-> {info['condition_number']:.4g}")
    return 0


def add_parser(subparsers) -> None:
    """Register `excite` on the `flexjoint-gen` subcommand parsers."""
    d = excite.Excitation()
    p = subparsers.add_parser("excite", help="write an exciting trajectory (CSV) for identification",
                              epilog="example: flexjoint-gen excite robots/panda.toml -o traj.csv --duration 30")
    p.add_argument("robot", help="robot description TOML")
    p.add_argument("-o", "--output", required=True, help="CSV file: t, q_<joint>, dq_<joint>, ddq_<joint>")
    p.add_argument("--duration", type=float, default=d.duration, help=f"s (default {d.duration:g})")
    p.add_argument("--base-frequency", type=float, default=d.base_frequency, help=f"Hz (default {d.base_frequency:g})")
    p.add_argument("--harmonics", type=int, default=d.harmonics, help=f"default {d.harmonics}")
    p.add_argument("--ramp", type=float, default=d.ramp, help=f"cosine ramp at each end, s (default {d.ramp:g})")
    p.add_argument("--max-velocity", type=float, default=d.max_velocity, help=f"default {d.max_velocity:g}")
    p.add_argument("--max-acceleration", type=float, default=d.max_acceleration,
                   help=f"default {d.max_acceleration:g}")
    p.add_argument("--iterations", type=int, default=d.iterations,
                   help=f"optimiser iterations (default {d.iterations})")
    p.add_argument("--seed", type=int, default=d.seed, help="seed of the random start")
    p.add_argument("--rate", type=float, default=1000.0, help="samples per second in the CSV (default 1000)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_excite)
