"""Metrics of a run, computed from the logged arrays alone.

Anyone can recompute them from a saved NPZ.

* ``task_rmse_m`` — RMS of the position error ‖p − p_d‖ along the task's translation axes over
  t ≥ 5 s (the whole run if it is shorter);
* ``task_max_error_m`` — the largest such error over the same window;
* ``orientation_rmse_rad``, ``orientation_max_error_rad`` — the same for the angle of R R_dᵀ
  of a pose task (null for a position task);
* ``max_abs_torque_nm`` — the largest applied |τ_j| (saturated at the limits);
  ``max_abs_commanded_torque_nm`` — the same before saturation;
* ``effort_nm2s`` — ∫‖τ‖² dt; ``effort_minus_gravity_nm2s`` — ∫‖τ − G(q)‖² dt;
* ``time_in_singular_region_s`` — time spent inside any joint-space singular region (ρ < 1);
* ``exit_singular_region_s`` — first time the arm is outside every region (0 if it starts
  outside; null if it never gets out);
* ``min_singularity_measure`` — the smallest s(q) along the run;
* ``diverged`` — whether the run was stopped by a non-finite or runaway state.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["METRICS", "RMSE_WINDOW_START_S", "compute_metrics", "metrics_from_arrays"]

RMSE_WINDOW_START_S = 5.0

METRICS = (
    "task_rmse_m",
    "task_max_error_m",
    "orientation_rmse_rad",
    "orientation_max_error_rad",
    "max_abs_torque_nm",
    "max_abs_commanded_torque_nm",
    "effort_nm2s",
    "effort_minus_gravity_nm2s",
    "time_in_singular_region_s",
    "exit_singular_region_s",
    "min_singularity_measure",
    "diverged",
)
"""The keys of :func:`metrics_from_arrays`, in the order tables and CSV columns use."""


def _finite(v: float) -> float | None:
    return float(v) if v is not None and math.isfinite(v) else None


def metrics_from_arrays(*, t: np.ndarray, p: np.ndarray, p_d: np.ndarray, tau: np.ndarray,
                        tau_cmd: np.ndarray, gravity: np.ndarray, s: np.ndarray, rho: np.ndarray,
                        position_axes: np.ndarray, diverged: bool,
                        orientation_error: np.ndarray | None = None) -> dict:
    """The metrics from the logged arrays (see the module docstring).

    Args:
        t: Times [s], shape (k,).
        p: Frame position [m], shape (k, 3).
        p_d: Its reference [m], shape (k, 3).
        tau: Applied torques [N·m], shape (k, n).
        tau_cmd: Commanded torques (before saturation) [N·m], shape (k, n).
        gravity: G(q) [N·m], shape (k, n).
        s: Singularity measure, shape (k,).
        rho: Normalised region distances, shape (k, r).
        position_axes: Unit rows of the task's translation axes in the world, shape (mp, 3).
        diverged: The run's divergence flag.
        orientation_error: Angle of R R_dᵀ [rad] of a pose task, shape (k,), or None.
    """
    k = len(t)
    dt = float(t[1] - t[0]) if k > 1 else 0.0
    err = np.linalg.norm((p - p_d) @ position_axes.T, axis=1)
    window = t >= RMSE_WINDOW_START_S - 1e-9
    if not np.any(window):
        window = np.ones(k, dtype=bool)
    inside = np.any(rho < 1.0, axis=1) if rho.shape[1] else np.zeros(k, dtype=bool)
    out_idx = np.flatnonzero(~inside)
    # Rectangle rule over the held samples: each torque acts for one period.
    held = slice(0, max(k - 1, 1))
    rot_rmse = rot_max = None
    if orientation_error is not None and len(orientation_error) == k:
        rot_rmse = _finite(np.sqrt(np.mean(orientation_error[window] ** 2)))
        rot_max = _finite(np.max(orientation_error[window]))
    return {
        "task_rmse_m": _finite(np.sqrt(np.mean(err[window] ** 2))),
        "task_max_error_m": _finite(np.max(err[window])),
        "orientation_rmse_rad": rot_rmse,
        "orientation_max_error_rad": rot_max,
        "max_abs_torque_nm": _finite(np.max(np.abs(tau))),
        "max_abs_commanded_torque_nm": _finite(np.max(np.abs(tau_cmd))),
        "effort_nm2s": _finite(np.sum(tau[held] ** 2) * dt),
        "effort_minus_gravity_nm2s": _finite(np.sum((tau[held] - gravity[held]) ** 2) * dt),
        "time_in_singular_region_s": float(np.sum(inside[held]) * dt),
        "exit_singular_region_s": float(t[out_idx[0]]) if len(out_idx) else None,
        "min_singularity_measure": _finite(np.min(s)),
        "diverged": bool(diverged),
    }


def compute_metrics(result) -> dict:
    """The metrics of a :class:`~elregion.sim.SimulationResult`."""
    return metrics_from_arrays(
        t=result.t, p=result.p, p_d=result.p_d, tau=result.tau, tau_cmd=result.tau_cmd,
        gravity=result.gravity, s=result.s, rho=result.rho, position_axes=result.position_axes,
        diverged=result.diverged, orientation_error=result.orientation_error,
    )
