"""Identification stage 2: raw log samples -> filtered signals on a uniform grid, with their derivatives.

What a log from a non-real-time thread needs before a regression can use it, in order:

1. rows repeated with the same time stamp (exact duplicates) are dropped, and so are stale rows
   (every value equal to the previous row's under a new time stamp: the logger re-sent an old sample);
2. a uniform grid is rebuilt from the remaining time stamps (step: their median spacing) and every
   signal is interpolated onto it (skipped ticks and jitter vanish here): the link-side torques
   linearly (a cubic spline through their noisy samples overshoots across a skipped stretch and
   feeds low-frequency noise through the filter: on the Panda's messy logs it more than doubled
   the scatter of K), every other signal by a cubic spline (positions are differentiated, where a
   piecewise-linear interpolant's kinks bias the accelerations; the motor torque carries the
   motor's fast dynamics, where a chord's error biased B_m by 5 standard deviations);
3. every signal is low-pass filtered by the same zero-phase filter (Butterworth, run forward and
   backward: no delay, so torques and positions stay aligned);
4. velocities and accelerations are central differences of the filtered positions (a logged
   velocity is not used, since loggers often delay it; its delay against the positions is measured
   and reported), and the filter's start-up transient is cut from both ends;
5. the samples are decimated to RATE_PER_CUTOFF times the cut-off: neighbouring filtered samples
   carry the same noise, so keeping them all would make the regression's standard deviations lie.

The cut-off, unless given, is twenty times the frequency below which 99.99 % of the position
signals' power lies (at least 2 Hz, at most 0.4 of the Nyquist frequency).  The regressor is
nonlinear in the positions, so filtering does not commute with it: the motion's whole band, up to
its highest harmonic and well beyond, must pass untouched (a cut-off at five times the band biased
a viscous coefficient by 5 % on a noise-free log); the sensor noise far above it does not pass.
Every choice is returned in `Signals.report`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import FlexjointError
from .log import Log, LogError

FILTER_ORDER = 4
MIN_CUTOFF = 2.0  # Hz
CUTOFF_PER_BANDWIDTH = 20.0
POWER_FRACTION = 0.9999
RATE_PER_CUTOFF = 4.0  # decimated sample rate / cut-off
POSITIONS = ("q", "qm")
GRID_PER_ROW = 100  # a grid with more samples than this per kept row would interpolate across pauses, not ticks
LINEAR = ("tau",)  # the signals interpolated linearly (step 2)
MISSING_SCIPY = "identification needs SciPy's signal module: pip install 'flexjoint_gen[identify]'"


@dataclass(frozen=True)
class Signals:
    """Filtered signals on a uniform grid: t (N,), each signal (N, n); derivatives `dq`, `ddq`, `dqm`, `ddqm`."""

    t: np.ndarray
    values: dict[str, np.ndarray]
    report: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]

    def has(self, name: str) -> bool:
        return name in self.values

    def window(self, start: int, stop: int) -> Signals:
        return Signals(self.t[start:stop], {k: v[start:stop] for k, v in self.values.items()}, self.report)


def scipy_signal():
    """SciPy's signal and interpolate modules, or the one-line error saying how to install them."""
    try:
        from scipy import interpolate, signal
    except ImportError:
        raise FlexjointError(MISSING_SCIPY) from None
    return signal, interpolate


def drop_repeated_rows(log: Log) -> tuple[np.ndarray, dict[str, np.ndarray], dict]:
    """Step 1: exact duplicates and stale rows out; a time stamp repeated with other values is refused."""
    stacked = np.column_stack([log.signals[s] for s in sorted(log.signals)])
    same_time = np.diff(log.t) == 0
    same_values = np.all(np.diff(stacked, axis=0) == 0, axis=1)
    conflicting = np.flatnonzero(same_time & ~same_values)
    if conflicting.size:
        k = conflicting[0]
        raise LogError(f"{log.source}: t: line {k + 3}: time stamp {log.t[k]:g} s repeated with other values "
                       f"({conflicting.size} such rows)")
    drop = np.concatenate([[False], same_values])
    keep = ~drop
    report = {"rows": int(log.n_samples), "duplicates_dropped": int(np.count_nonzero(same_time)),
              "stale_dropped": int(np.count_nonzero(same_values & ~same_time))}
    if np.count_nonzero(keep) < 10:
        raise LogError(f"{log.source}: fewer than 10 distinct samples after dropping repeated rows")
    return log.t[keep], {s: v[keep] for s, v in log.signals.items()}, report


def prepare(log: Log, cutoff: float | None = None, step: float | None = None, decimate: bool = True) -> Signals:
    """Steps 1-5 of the module docstring; `cutoff` (Hz) and the grid `step` (s) default as described there.

    `decimate=False` keeps every grid sample (step 5 skipped).
    """
    signal, interpolate = scipy_signal()
    t, raw, report = drop_repeated_rows(log)
    spacing = np.diff(t)
    chosen = step is not None
    step = float(np.median(spacing)) if step is None else float(step)
    if not step > 0:
        raise LogError(f"{log.source}: t: grid step must be positive, got {step:g}")
    count = int(np.floor((t[-1] - t[0]) / step)) + 1
    if count > GRID_PER_ROW * t.size:  # a pause in the log, or a step far below the logged spacing
        k = int(np.argmax(spacing))
        raise LogError(f"{log.source}: t: a uniform grid of {step:g} s would hold {count} samples for {t.size} "
                       f"rows (largest gap {spacing[k]:g} s, after t = {t[k]:g} s): "
                       + ("choose a larger grid step" if chosen else "split the log there"))
    grid = t[0] + step * np.arange(count)
    regridded = {s: interpolate.make_interp_spline(t, v, k=1 if s in LINEAR else 3, axis=0)(grid)
                 for s, v in raw.items()}
    nyquist = 0.5 / step
    if cutoff is None:
        cutoff = float(np.clip(CUTOFF_PER_BANDWIDTH * _bandwidth(regridded, step), MIN_CUTOFF, 0.4 * nyquist))
    if not 0 < cutoff < nyquist:
        raise LogError(f"{log.source}: cutoff: {cutoff:g} Hz must be in (0, {nyquist:g}) Hz (the grid's Nyquist)")
    sos = signal.butter(FILTER_ORDER, cutoff / nyquist, output="sos")
    filtered = {s: signal.sosfiltfilt(sos, v, axis=0) for s, v in regridded.items()}
    values = dict(filtered)
    for position in POSITIONS:
        if position in filtered:
            values[f"d{position}"] = np.gradient(filtered[position], step, axis=0)
            values[f"dd{position}"] = np.gradient(values[f"d{position}"], step, axis=0)
    edge = int(np.ceil(1.0 / (cutoff * step)))  # one period of the cut-off: the filter's transient
    if len(grid) <= 2 * edge + 10:
        raise LogError(f"{log.source}: t: {grid[-1] - grid[0]:g} s is too short for a {cutoff:g} Hz filter "
                       f"(needs more than {2 * edge * step:g} s)")
    every = max(1, int(1.0 / (RATE_PER_CUTOFF * cutoff * step))) if decimate else 1
    report |= {"grid_step": step, "grid_samples": int(len(grid) - 2 * edge), "cutoff_hz": cutoff,
               "decimation": every,
               "filter": f"Butterworth order {FILTER_ORDER}, zero-phase (forward-backward)",
               "edge_trimmed_s": edge * step, "largest_gap_s": float(spacing.max()),
               "velocity_lag_s": _velocity_lag(filtered, values, step)}
    cut = slice(edge, len(grid) - edge, every)
    return Signals(grid[cut], {k: v[cut] for k, v in values.items()}, report)


def _bandwidth(regridded: dict[str, np.ndarray], step: float) -> float:
    """The frequency below which POWER_FRACTION of the (mean-removed) position signals' power lies."""
    q = regridded["q"] - regridded["q"].mean(axis=0)
    power = np.sum(np.abs(np.fft.rfft(q * np.hanning(len(q))[:, None], axis=0)) ** 2, axis=1)
    freqs = np.fft.rfftfreq(len(q), step)
    share = np.cumsum(power) / max(power.sum(), 1e-300)
    return float(freqs[min(np.searchsorted(share, POWER_FRACTION), len(freqs) - 1)])


def _velocity_lag(filtered: dict, values: dict, step: float) -> float | None:
    """Delay of the logged velocity behind the derivative of the logged position (s), by cross-correlation."""
    if "dq" not in filtered:
        return None
    logged, derived = filtered["dq"], values["dq"]
    max_shift = int(0.05 / step)  # 50 ms
    shifts = range(-max_shift, max_shift + 1)
    n = len(logged)
    score = [np.sum(logged[max(s, 0):n + min(s, 0)] * derived[max(-s, 0):n - max(s, 0)]) for s in shifts]
    return float(shifts[int(np.argmax(score))] * step)
