"""Identification stage 4: tau = W beta -> beta by ordinary and weighted least squares, with its statistics.

Ordinary least squares first; then each joint's rows are weighted by the inverse of that joint's
residual standard deviation sigma_j (the joints' torque sensors differ in noise) and the fit is
redone (weighted least squares, Gautier's classical choice).  The covariance of the estimate is
(W^T S^-1 W)^-1 with S = diag(sigma_j^2) (the residuals' own estimate, scaled by the degrees of
freedom), the standard deviation of a parameter its diagonal's square root.  A parameter whose
relative standard deviation exceeds POOR_RELATIVE_STD is reported as poorly excited: the
trajectory does not determine it (its value is then the prior's business, consistent.py).  The
condition number is that of W with unit-norm columns, which the choice of units cannot inflate.
The normal equations are kept: the physically consistent fit minimises the same weighted cost.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import FlexjointError

POOR_RELATIVE_STD = 0.10  # std / |value| above this: poorly excited


@dataclass(frozen=True)
class Fit:
    """A least-squares fit of tau = W beta: values, standard deviations and the weighted normal equations."""

    names: tuple[str, ...]
    values: np.ndarray
    std: np.ndarray
    joint_sigma: np.ndarray  # per-joint residual standard deviation (the weights' inverse)
    condition_number: float
    normal_matrix: np.ndarray  # W^T S^-1 W
    normal_rhs: np.ndarray  # W^T S^-1 tau
    weighted_tau_square: float  # tau^T S^-1 tau
    samples: int

    @property
    def relative_std(self) -> np.ndarray:
        return self.std / np.maximum(np.abs(self.values), 1e-12)

    def poorly_excited(self) -> list[str]:
        return [name for name, r in zip(self.names, self.relative_std) if r > POOR_RELATIVE_STD]

    def weighted_cost(self, beta: np.ndarray) -> float:
        """sum over rows of (tau - W beta)^2 / sigma_j^2, from the normal equations."""
        return float(beta @ self.normal_matrix @ beta - 2 * self.normal_rhs @ beta + self.weighted_tau_square)


def fit(w: np.ndarray, tau: np.ndarray, names: tuple[str, ...], weighted: bool = True) -> Fit:
    """OLS (weighted=False) or OLS then WLS on W (N, n, p) and tau (N, n) (module docstring)."""
    count, n, p = w.shape
    if count * n <= p:
        raise FlexjointError(f"identify: {count} samples x {n} joints cannot determine {p} parameters")
    sigma = np.ones(n)
    beta = _solve(w, tau, sigma)
    if weighted:
        sigma = _joint_sigma(w, tau, beta, p)
        beta = _solve(w, tau, sigma)
    scaled = (w / sigma[None, :, None]).reshape(count * n, p)
    target = (tau / sigma).reshape(count * n)
    residual = target - scaled @ beta
    dof = max(count * n - p, 1)
    variance = float(residual @ residual) / dof  # 1 when the weights are right; scales the covariance
    normal = scaled.T @ scaled
    covariance = np.linalg.pinv(normal, rcond=1e-12) * variance
    return Fit(names, beta, np.sqrt(np.maximum(np.diag(covariance), 0.0)), sigma * np.sqrt(variance),
               scaled_condition_number(scaled, normal), normal, scaled.T @ target, float(target @ target), count)


def scaled_condition_number(w: np.ndarray, normal: np.ndarray | None = None) -> float:
    """Condition number of W (rows, p) with unit-norm columns, from the eigenvalues of its normal matrix."""
    normal = w.T @ w if normal is None else normal
    norms = np.sqrt(np.maximum(np.diag(normal), 0.0))
    norms = np.where(norms > 0, norms, 1.0)
    eig = np.linalg.eigvalsh(normal / np.outer(norms, norms))
    return float(np.sqrt(eig[-1] / eig[0])) if eig[0] > 0 else float("inf")


def _solve(w: np.ndarray, tau: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    count, n, p = w.shape
    scaled = (w / sigma[None, :, None]).reshape(count * n, p)
    return np.linalg.lstsq(scaled, (tau / sigma).reshape(count * n), rcond=None)[0]


def _joint_sigma(w: np.ndarray, tau: np.ndarray, beta: np.ndarray, p: int) -> np.ndarray:
    """Per-joint residual standard deviation of a fit (floored so that a perfect joint keeps a finite weight)."""
    residual = tau - w @ beta
    sigma = np.sqrt(np.mean(residual**2, axis=0) * w.shape[0] / max(w.shape[0] - p / w.shape[1], 1.0))
    return np.maximum(sigma, 1e-9 * max(float(sigma.max()), 1e-12))


def prediction_errors(w: np.ndarray, tau: np.ndarray, beta: np.ndarray) -> dict:
    """RMS error per joint, overall, and relative to the measured torques' RMS (what validation.json holds)."""
    residual = tau - w @ beta
    rms = np.sqrt(np.mean(residual**2, axis=0))
    overall = float(np.sqrt(np.mean(residual**2)))
    return {"rms_per_joint": rms.tolist(), "rms": overall,
            "relative": overall / max(float(np.sqrt(np.mean(tau**2))), 1e-300), "samples": int(tau.shape[0])}
