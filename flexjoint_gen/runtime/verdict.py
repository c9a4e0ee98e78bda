"""The outcome of a run in one word, and the exit status the command line gives it.

    diverged            the state left the engine's bounds or became non-finite      exit 3
    left a joint range  a link position went outside its range at some time          exit 4
    saturated           a joint was at its torque limit in the final window          exit 4
    did not track       final error (mean |q_d - q| over the final window, worst      exit 4
                        joint) above the tolerance
    tracked             none of the above                                            exit 0

The first that applies, in this order, is the verdict.
"""

from __future__ import annotations

DEFAULT_TOLERANCE = 1e-2  # rad or m
EXIT_CODES = {"tracked": 0, "did not track": 4, "saturated": 4, "left a joint range": 4, "diverged": 3}


def verdict(metrics: dict, tolerance: float = DEFAULT_TOLERANCE) -> str:
    """The verdict of a run's metrics (module docstring)."""
    if metrics.get("diverged", False):
        return "diverged"
    if metrics.get("position_limit_violated", False):
        return "left a joint range"
    if metrics.get("time_saturated_final", 0.0) > 0:
        return "saturated"
    if not metrics.get("final_error", float("inf")) <= tolerance:
        return "did not track"
    return "tracked"


def verdict_line(name: str, metrics: dict, tolerance: float = DEFAULT_TOLERANCE) -> str:
    """One line saying what happened and why, e.g. `did not track: final error 3.1e-02 > 1.0e-02 rad`."""
    why = {"diverged": f"the state blew up by t = {metrics.get('t_end', float('nan')):.2f} s",
           "left a joint range": f"joint {metrics.get('position_limit_joint')} left its range at "
                                 f"t = {metrics.get('position_limit_time') or 0.0:.3f} s",
           "saturated": f"{metrics.get('time_saturated_final', 0.0):.2f} s at the torque limit in the final window",
           "did not track": f"final error {metrics.get('final_error', float('nan')):.2e} > {tolerance:.1e}",
           "tracked": f"final error {metrics.get('final_error', float('nan')):.2e} <= {tolerance:.1e}"}[name]
    return f"{name}: {why}"
