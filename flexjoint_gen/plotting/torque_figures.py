"""Identification figure: measured against predicted joint torques, one row per joint, and the residuals."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .figures import DPI  # noqa: E402


def _lay_out(fig) -> None:
    """`tight_layout` once, then no layout engine: savefig would otherwise run a second, draw-free layout pass
    (matplotlib keeps a placeholder engine after tight_layout): a quarter of a figure's time, same pixels."""
    fig.tight_layout()
    fig.set_layout_engine(None)


def torque_figure(t: np.ndarray, measured: np.ndarray, predicted: np.ndarray, joints: list[str], which: str,
                  path) -> None:
    """Per joint: measured and predicted torque (left), residual (right), RMS in the title; PNG at `path`."""
    n = measured.shape[1]
    fig, axes = plt.subplots(n, 2, figsize=(11, 1.9 * n + 0.8), sharex=True, squeeze=False,
                             dpi=DPI)
    for j in range(n):
        residual = measured[:, j] - predicted[:, j]
        left, right = axes[j]
        left.plot(t, measured[:, j], lw=0.8, label="measured")
        left.plot(t, predicted[:, j], lw=0.8, ls="--", label="predicted")
        left.set_ylabel(f"{joints[j]}\nN m")
        right.plot(t, residual, lw=0.6, color="tab:red")
        right.set_title(f"residual, RMS {np.sqrt(np.mean(residual**2)):.3g} N m", fontsize=8)
    axes[0, 0].legend(fontsize=7, loc="upper right")
    axes[0, 0].set_title(f"joint torques on the {which}", fontsize=9)
    axes[-1, 0].set_xlabel("t (s)")
    axes[-1, 1].set_xlabel("t (s)")
    _lay_out(fig)
    fig.savefig(path, format="png", dpi=DPI)
    plt.close(fig)
