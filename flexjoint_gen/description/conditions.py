"""Stage 1 (description): named run conditions, the world a closed loop runs in (sensors, timing, friction).

A condition profile says what the controller is given instead of the exact state x = [q, q', q_m, q_m']:

    encoder_counts         counts per revolution (per metre for a prismatic joint) of the link-side
                           position sensor; 0: exact.  A position is rounded to the nearest count.
    motor_encoder_counts   the same for the motor position (already divided by the gear ratio, as
                           the arm's driver reports it); 0: exact.
    position_noise         standard deviation of white noise added to every measured position after
                           quantization (rad or m, seeded per run); 0: none.
    velocity_cutoff        Hz; velocities are not measured but estimated from the measured positions by
                           a first-order filtered difference, v_k = a v_(k-1) + (1 - a) (p_k - p_(k-1)) / Ts,
                           a = exp(-2 pi f_c Ts), as robot drivers provide them; 0: the exact velocity.
    delay                  whole samples between the measurement and the torque it produces being
                           applied (the torque computed at t_k acts over [t_(k+d), t_(k+d+1))); 0: none.
    friction_scale         factor on the description's Coulomb friction in the true plant (1: as described).

`ideal` is built in (everything exact, no delay: the paper's setting).  `realistic` has the defaults
below, which every description inherits and may override in `[conditions.realistic]`; a description may
add profiles of its own (`[conditions.my_lab]`, starting from `ideal`'s values).
"""

from __future__ import annotations

import math

from ..errors import DescriptionError

IDEAL = {"encoder_counts": 0.0, "motor_encoder_counts": 0.0, "position_noise": 0.0, "velocity_cutoff": 0.0,
         "delay": 0, "friction_scale": 1.0}
# realistic: a 20-bit link-side encoder, a 23-bit-equivalent motor side (a 2^16 count motor encoder behind
# a ~100:1 gear), 1e-5 rad of noise, a 200 Hz velocity filter and one sample of delay (the torque
# computed from a measurement is applied at the next tick, as in Franka's FCI and UR's RTDE loops)
REALISTIC = {"encoder_counts": 2.0**20, "motor_encoder_counts": 2.0**23, "position_noise": 1e-5,
             "velocity_cutoff": 200.0, "delay": 1, "friction_scale": 1.0}
BUILT_IN = {"ideal": IDEAL, "realistic": REALISTIC}


def resolve_conditions(table, source: str) -> dict[str, dict]:
    """Every profile of a description's `[conditions]` table over the built-in ones, validated."""
    if not isinstance(table, dict):
        raise DescriptionError([f"{source}: conditions: must be a table of [conditions.NAME] tables"])
    problems, out = [], {name: dict(values) for name, values in BUILT_IN.items()}
    for name, values in table.items():
        where = f"{source}: conditions.{name}"
        if name == "ideal":
            problems.append(f"{where}: the ideal profile is built in and cannot be changed")
            continue
        if not isinstance(values, dict):
            problems.append(f"{where}: must be a table")
            continue
        profile = dict(BUILT_IN.get(name, IDEAL))
        for key, value in values.items():
            if key not in IDEAL:
                problems.append(f"{where}.{key}: unknown field (allowed: {', '.join(IDEAL)})")
                continue
            rule = _rule(key, value)
            if rule:
                problems.append(f"{where}.{key}: {rule}, got {value!r}")
                continue
            profile[key] = int(value) if key == "delay" else float(value)
        out[name] = profile
    if problems:
        raise DescriptionError(problems)
    return out


def _rule(key: str, value) -> str:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        return "must be a finite number"
    if key == "delay":
        return "" if isinstance(value, int) and 0 <= value <= 100 else "must be a whole number of samples, 0 to 100"
    return "" if value >= 0 else "must be >= 0"
