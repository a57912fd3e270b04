"""Fit the ROM's ``A`` and ``B`` from trajectories, and measure the fit.

The step is linear in the coefficients, ``x_z' = A_z x_z + B[0,z] (T_oa - T_z) + B[1,z] m_z (T_s -
T_z) + B[2,z] (T_nbr - T_z) + B[3,z] Q_z`` with ``x = (T - mean_output) / C``, so a one-step
least-squares fit per zone (``one_step``) is exact on noise-free data; with noisy sensors its
regressors carry the noise and bias it.  ``output_error`` (the default) starts there and
minimises the open-loop simulation error of whole days instead (each day simulated from its
first measurement with :func:`lbcx.building.physics.step`, the plant's own step), which noise in
the measured temperatures does not bias.  Standard errors come from the Jacobian at the optimum.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from lbcx.building import physics as phy
from lbcx.building.physics import N_ZONES, Building
from lbcx.identify.data import Trajectories

METHODS = ("output_error", "one_step")
#: Coefficients per zone: A, then the four rows of B.
N_COEF = 1 + 4


def with_coefficients(prior: Building, theta: np.ndarray) -> Building:
    """``prior`` with ``A`` and ``B`` from ``theta`` ``[5 coefficients, 5 zones]`` (A, then B's rows)."""
    theta = np.asarray(theta, dtype=float).reshape(N_COEF, N_ZONES)
    return dataclasses.replace(prior, A=tuple(map(float, theta[0])),
                               B=tuple(tuple(map(float, row)) for row in theta[1:]))


def coefficients(b: Building) -> np.ndarray:
    """``[5, 5]``: A, then the four rows of B, per zone."""
    return np.vstack([np.asarray(b.A), np.asarray(b.B)])


def regressors(b: Building, T: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``[..., 5 zones, 5]``: per zone the terms that multiply A, B[0..3] in the step (from ``T``).

    The step is linear in the coefficients, so each term is :func:`lbcx.building.physics.step` with
    that coefficient 1 in every zone and the others 0: the plant's own step, not a second derivation.
    """
    x = b.state_from_temps(T)
    unit = np.eye(N_COEF)[:, :, None] * np.ones(N_ZONES)  # [coefficient, 5 coefficients, 5 zones]
    return np.stack([phy.step(with_coefficients(b, e), x, u, w, T=T) for e in unit], axis=-1)


def simulate(b: Building, traj: Trajectories) -> np.ndarray:
    """``[D, N, 5]``: each day's zone temperatures simulated open loop from its first measurement."""
    x = b.state_from_temps(traj.T[:, 0])
    out = np.empty_like(traj.T)
    out[:, 0] = traj.T[:, 0]
    for t in range(traj.T.shape[1] - 1):
        x = phy.step(b, x, traj.u[:, t], traj.w[:, t])
        out[:, t + 1] = phy.temps(b, x)
    return out


def one_step_rmse(b: Building, traj: Trajectories) -> np.ndarray:
    """``[5]``: RMSE (K) per zone of the next temperature predicted from the measured one, step by step."""
    x_next = phy.step(b, b.state_from_temps(traj.T[:, :-1]), traj.u[:, :-1], traj.w[:, :-1])
    return np.sqrt(np.mean((phy.temps(b, x_next) - traj.T[:, 1:]) ** 2, axis=(0, 1)))


def open_loop_rmse(b: Building, traj: Trajectories) -> np.ndarray:
    """``[5]``: RMSE (K) per zone of each day simulated open loop from its first measurement (24 h a day)."""
    return np.sqrt(np.mean((simulate(b, traj)[:, 1:] - traj.T[:, 1:]) ** 2, axis=(0, 1)))


@dataclass
class Fit:
    """An identified model and what it cost and achieved."""

    building: Building
    method: str
    #: ``[5, 5]`` standard errors of A and B's rows, per zone.
    stderr: np.ndarray
    seconds: float
    train_days: tuple[str, ...]
    stats: dict[str, list[float]] = field(default_factory=dict)


def _one_step(prior: Building, traj: Trajectories) -> tuple[np.ndarray, np.ndarray]:
    """Least squares per zone on the one-step targets; ``(theta, stderr)`` each ``[5, 5]``."""
    X = regressors(prior, traj.T[:, :-1], traj.u[:, :-1], traj.w[:, :-1]).reshape(-1, N_ZONES, N_COEF)
    y = prior.state_from_temps(traj.T[:, 1:]).reshape(-1, N_ZONES)
    theta, se = np.empty((N_COEF, N_ZONES)), np.empty((N_COEF, N_ZONES))
    for z in range(N_ZONES):
        coef, *_ = np.linalg.lstsq(X[:, z], y[:, z], rcond=None)
        resid = y[:, z] - X[:, z] @ coef
        dof = max(len(y) - N_COEF, 1)
        cov = (resid @ resid / dof) * np.linalg.pinv(X[:, z].T @ X[:, z])
        theta[:, z], se[:, z] = coef, np.sqrt(np.clip(np.diag(cov), 0.0, None))
    return theta, se


def _output_error(prior: Building, traj: Trajectories, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Levenberg-Marquardt on the open-loop temperature error of all days; ``(theta, stderr)``."""
    scale = np.maximum(np.abs(start), 1e-6)  # coefficients differ by orders of magnitude

    def residuals(z: np.ndarray) -> np.ndarray:
        return (simulate(with_coefficients(prior, z * scale.ravel()), traj)[:, 1:] - traj.T[:, 1:]).ravel()

    res = least_squares(residuals, np.ones(start.size), method="lm", x_scale="jac", xtol=1e-12, ftol=1e-12)
    theta = res.x * scale.ravel()
    J = res.jac / scale.ravel()
    dof = max(res.fun.size - theta.size, 1)
    cov = (res.fun @ res.fun / dof) * np.linalg.pinv(J.T @ J)
    return theta.reshape(N_COEF, N_ZONES), np.sqrt(np.clip(np.diag(cov), 0.0, None)).reshape(N_COEF, N_ZONES)


def identify(traj: Trajectories, prior: Building, method: str = "output_error",
             held_out: Trajectories | None = None) -> Fit:
    """Fit A and B of ``prior``'s structure to ``traj``; RMSE per zone on it and on ``held_out``."""
    if method not in METHODS:
        raise ValueError(f"identify: method {method!r} unknown; expected one of {list(METHODS)}")
    tic = time.perf_counter()
    theta, se = _one_step(prior, traj)
    if method == "output_error":
        theta, se = _output_error(prior, traj, theta)
    b = with_coefficients(prior, theta)
    stats = {"train_one_step_rmse_k": one_step_rmse(b, traj).tolist(),
             "train_open_loop_rmse_k": open_loop_rmse(b, traj).tolist()}
    if held_out is not None:
        stats |= {"held_out_one_step_rmse_k": one_step_rmse(b, held_out).tolist(),
                  "held_out_open_loop_rmse_k": open_loop_rmse(b, held_out).tolist()}
    return Fit(b, method, se, time.perf_counter() - tic, traj.days, stats)
