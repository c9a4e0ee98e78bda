"""Pipeline stage 8: `SimulationResult` -> paper-style figures (matplotlib, Agg, never plt.show()).

Kinds follow the paper's figures (section 4), each with a stage-timeline strip:

    fig1_1  regulation: q_d, q and the estimate q_md^          (Figure 1.1)
    fig1_2  link and motor errors e, e_m                       (Figure 1.2)
    fig2_1  tracking: q_d and q                                (Figure 2.1)
    fig2_2  q_md^ and q_m                                      (Figure 2.2)
    fig2_3  e and e_m                                          (Figure 2.3)
    fig2_4  estimates of J_l and C_l against their true values (Figure 2.4)
    estimates  every base-parameter estimate relative to its true value
    torque     the held control torque tau
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

CAPTIONS = {
    "fig1_1": "Figure 1.1 Regulation: desired and actual link position, estimate of the desired motor position",
    "fig1_2": "Figure 1.2 The link and motor rotor position error",
    "fig2_1": "Figure 2.1 Tracking: the desired and actual link trajectory",
    "fig2_2": "Figure 2.2 The estimate of desired motor rotor trajectory and the actual trajectory",
    "fig2_3": "Figure 2.3 The link and motor rotor position error",
    "fig2_4": "Figure 2.4 The adaptation process for J_l and C_l",
    "estimates": "Base-parameter estimates relative to their true values",
    "torque": "Control torque (zero-order hold)",
}
FIGURES = tuple(CAPTIONS)


def _joint_label(symbol: str, j: int, n: int) -> str:
    return symbol if n == 1 else f"{symbol}[{j + 1}]"


def _lines(ax, t, series: list[tuple[str, np.ndarray, str]]) -> None:
    for label, values, style in series:
        n = values.shape[1]
        for j in range(n):
            ax.plot(t, values[:, j], style, label=_joint_label(label, j, n), linewidth=1.2)


def _stage_strip(ax, res) -> None:
    ax.step(res.t, res.stage, where="post", color="tab:gray", linewidth=0.8)
    ax.set_ylim(-0.2, 2.5)
    ax.set_yticks([1, 2] if res.controller != "pd_gravity" else [0])
    ax.set_ylabel("stage")
    ax.set_xlabel("time t [s]")
    ax.set_title(f"{res.metrics.get('stage_switches', 0)} stage switches ({res.switching} rule)", fontsize=8)


def _estimate_series(res, names: tuple[str, ...]) -> list[tuple[str, np.ndarray, np.ndarray]]:
    out = []
    for name in names:
        if name in res.parameter_names:
            k = res.parameter_names.index(name)
            out.append((name, res.P_hat[:, k], res.true_parameters[k]))
    return out


def _draw(kind: str, ax, res) -> None:
    t = res.t
    if kind in ("fig1_1", "fig2_1"):
        series = [("q_d", res.qd, "--"), ("q", res.q, "-")]
        if kind == "fig1_1":
            series.append(("q_md^", res.qmd_hat, ":"))
        _lines(ax, t, series)
        ax.set_ylabel("angle [rad]")
    elif kind == "fig2_2":
        _lines(ax, t, [("q_md^", res.qmd_hat, "--"), ("q_m", res.qm, "-")])
        ax.set_ylabel("motor angle [rad]")
    elif kind in ("fig1_2", "fig2_3"):
        _lines(ax, t, [("e", res.e, "-"), ("e_m", res.em, "--")])
        ax.set_ylabel("error [rad]")
    elif kind == "fig2_4":
        labels = {"ZZ1": "J_l^ [kg m^2]", "FV1": "C_l^ [N m s/rad]"}
        for name, values, true in _estimate_series(res, ("ZZ1", "FV1")):
            line = ax.plot(t, values, label=labels[name])[0]
            ax.axhline(true, color=line.get_color(), linestyle=":", label=f"true {labels[name].split()[0][:-1]}")
        ax.set_ylabel("estimate")
    elif kind == "estimates":
        for name, values, true in _estimate_series(res, res.parameter_names):
            if abs(true) > 1e-9:
                ax.plot(t, values / true, label=name, linewidth=0.8)
        ax.axhline(1.0, color="k", linestyle=":")
        ax.set_ylabel("estimate / true value [-]")
    elif kind == "torque":
        _lines(ax, t, [("tau", res.tau, "-")])
        ax.set_ylabel("torque [N m]")
    else:
        raise ValueError(f"unknown figure kind {kind!r}; choose from {', '.join(FIGURES)}")


def plot(res, kind: str, path: str | Path | None = None, title: str | None = None):
    """One figure of `kind` with its stage strip; saved as PNG if `path` is given."""
    fig, (ax, strip) = plt.subplots(2, 1, sharex=True, figsize=(7.5, 5.0), gridspec_kw={"height_ratios": [4, 1]})
    _draw(kind, ax, res)
    ax.grid(True, alpha=0.3)
    _, labels = ax.get_legend_handles_labels()
    if len(labels) <= 12:
        ax.legend(loc="best", fontsize=8)
    ax.set_title(title or CAPTIONS[kind], fontsize=9)
    _stage_strip(strip, res)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
