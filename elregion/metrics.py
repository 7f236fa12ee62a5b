"""Metrics of a run, computed from the logged arrays alone.

Anyone can recompute them from a saved NPZ. The *window* is where the transient is over:
t ≥ 5 s (:data:`RMSE_WINDOW_START_S`) for runs of at least 10 s; a shorter run uses its second
half, and says so in ``rmse_window_s`` (the window's start).

* ``task_rmse_m`` — RMS of the position error ‖p − p_d‖ along the task's translation axes over
  the window; ``task_max_error_m`` — the largest such error there;
* ``rmse_window_s`` — the window's start [s];
* ``orientation_rmse_rad``, ``orientation_max_error_rad`` — the same for the angle of R R_dᵀ
  of a pose task (null for a position task);
* ``max_abs_torque_nm`` — the largest applied |τ_j| (saturated at the limits);
  ``max_abs_commanded_torque_nm`` — the same before saturation;
* ``max_torque_ratio`` — the largest |τ_cmd,j| / limit_j (null without finite limits);
  ``saturation_fraction`` — the share of the window's samples in which some joint's command
  is at or beyond its limit: a torque pinned at the limit shows here;
* ``torque_rate_nm_s`` — mean |Δτ_j|/Δt of the applied torque over the window and the joints:
  what shakes a real arm (measurement noise amplified by the law shows up here);
* ``effort_nm2s`` — ∫‖τ‖² dt; ``effort_minus_gravity_nm2s`` — ∫‖τ − G(q)‖² dt;
* ``time_in_singular_region_s`` — time spent inside any joint-space singular region (ρ < 1);
* ``first_exit_singular_region_s`` — first time the arm is outside every region (0 if it starts
  outside); ``exit_singular_region_s`` — the *last* exit: from then on the arm stays outside
  to the end (0 if it never was inside; null if it ends inside);
* ``region_entries`` — how often the arm went into a region from outside (a start inside is
  not an entry);
* ``theta_settling_s`` — when the adaptive parameters settle: the first t after which the
  change over one period of the reference, ‖Θ̂(t' + T) − Θ̂(t')‖/‖Θ̂(t' + T)‖, stays below 5 %
  for every t' up to the end (T: the reference's period). From the controller's ``theta``
  channel (or ``theta_norm``); null for a controller without either, or a run shorter than T;
* ``min_singularity_measure`` — the smallest s(q) along the run;
* ``joint_limit_violation_rad`` — the largest amount [rad, or m for a prismatic joint] by which
  the plant's state went past a joint's position limit, before a hard stop acted
  (:mod:`elregion.plants`): with ``plant.joint_limits`` on, 0 for a run that never touches a
  stop, and what one integrator step of h penetrates before the stop acts for one that hits or
  leans on them (≈ |q̇| h at an impact, ½ |q̈| h² at rest on a stop);
  with the stops off, the real excursion. Null for a run saved without the plant's record;
* ``diverged`` — whether the run was stopped by a non-finite or runaway state.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["INTEGER_METRICS", "METRICS", "RMSE_WINDOW_START_S", "SETTLING_BAND", "compute_metrics",
           "metrics_from_arrays", "window_start"]

RMSE_WINDOW_START_S = 5.0
SETTLING_BAND = 0.05

METRICS = (
    "task_rmse_m",
    "task_max_error_m",
    "rmse_window_s",
    "orientation_rmse_rad",
    "orientation_max_error_rad",
    "max_abs_torque_nm",
    "max_abs_commanded_torque_nm",
    "max_torque_ratio",
    "saturation_fraction",
    "torque_rate_nm_s",
    "effort_nm2s",
    "effort_minus_gravity_nm2s",
    "time_in_singular_region_s",
    "first_exit_singular_region_s",
    "exit_singular_region_s",
    "region_entries",
    "theta_settling_s",
    "min_singularity_measure",
    "joint_limit_violation_rad",
    "diverged",
)
"""The keys of :func:`metrics_from_arrays`, in the order tables and CSV columns use."""
INTEGER_METRICS = ("region_entries",)
"""The metrics that are counts (whole numbers); the rest are floats, or ``diverged``."""


def _finite(v: float | None) -> float | None:
    return float(v) if v is not None and math.isfinite(v) else None


def _largest(excess: np.ndarray | None) -> float | None:
    """The largest finite entry of ``excess`` (0 for an empty one), or None without it."""
    if excess is None:
        return None
    values = np.asarray(excess, dtype=float)
    values = values[np.isfinite(values)]
    return float(values.max()) if values.size else 0.0


def window_start(t: np.ndarray) -> float:
    """Start of the evaluation window [s]: 5 s, or half of a run shorter than 10 s."""
    if len(t) == 0:
        return 0.0
    span = float(t[-1] - t[0])
    if span >= 2 * RMSE_WINDOW_START_S:
        return float(t[0]) + RMSE_WINDOW_START_S
    return float(t[0]) + 0.5 * span


def _settling(t: np.ndarray, theta: np.ndarray, period: float | None) -> float | None:
    """See ``theta_settling_s`` in the module docstring."""
    if period is None or not period > 0 or len(t) < 3:
        return None
    dt = float(t[1] - t[0])
    lag = int(round(period / dt))
    values = theta.reshape(len(t), -1)
    if lag <= 0 or lag >= len(t) or not np.all(np.isfinite(values)):
        return None
    later = values[lag:]
    change = np.linalg.norm(later - values[:-lag], axis=1)
    size = np.linalg.norm(later, axis=1)
    relative = np.where(size > 1e-12, change / np.maximum(size, 1e-300), 0.0)
    above = np.flatnonzero(relative >= SETTLING_BAND)
    if not len(above):
        return float(t[0])
    if above[-1] == len(relative) - 1:
        return None  # still changing at the end
    return float(t[above[-1] + 1])


def metrics_from_arrays(*, t: np.ndarray, p: np.ndarray, p_d: np.ndarray, tau: np.ndarray,
                        tau_cmd: np.ndarray, gravity: np.ndarray, s: np.ndarray, rho: np.ndarray,
                        position_axes: np.ndarray, diverged: bool,
                        orientation_error: np.ndarray | None = None,
                        theta: np.ndarray | None = None,
                        period: float | None = None,
                        joint_limit_excess: np.ndarray | None = None,
                        torque_limit: np.ndarray | None = None) -> dict:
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
        theta: The adaptive parameters at each sample, shape (k, ...), or None.
        period: Period of the reference [s] (None: it does not repeat).
        torque_limit: The applied torque limits [N·m], shape (n,) (None: not known).
        joint_limit_excess: How far past its limits each joint went at each sample, before a
            stop acted [rad or m], shape (k, n), or None (the metric is then null).
    """
    k = len(t)
    dt = float(t[1] - t[0]) if k > 1 else 0.0
    err = np.linalg.norm((p - p_d) @ position_axes.T, axis=1)
    start = window_start(t)
    window = t >= start - 1e-9
    inside = np.any(rho < 1.0, axis=1) if rho.shape[1] else np.zeros(k, dtype=bool)
    out_idx = np.flatnonzero(~inside)
    in_idx = np.flatnonzero(inside)
    entries = int(np.sum(inside[1:] & ~inside[:-1])) if k > 1 else 0
    if not len(in_idx):
        last_exit: float | None = 0.0
    elif in_idx[-1] == k - 1:
        last_exit = None  # inside at the end
    else:
        last_exit = float(t[in_idx[-1] + 1])
    # Rectangle rule over the held samples: each torque acts for one period.
    held = slice(0, max(k - 1, 1))
    rot_rmse = rot_max = None
    if orientation_error is not None and len(orientation_error) == k:
        rot_rmse = _finite(np.sqrt(np.mean(orientation_error[window] ** 2)))
        rot_max = _finite(np.max(orientation_error[window]))
    ratio = saturated = None
    if torque_limit is not None and np.all(np.isfinite(torque_limit)) and k:
        share = np.abs(tau_cmd) / np.asarray(torque_limit, dtype=float)
        ratio = _finite(float(np.nanmax(share)))
        at_limit = np.any(share[window] >= 1.0 - 1e-9, axis=1)
        saturated = float(np.mean(at_limit)) if at_limit.size else None
    rate = None
    w_idx = np.flatnonzero(window)
    if dt > 0 and len(w_idx) > 1:
        rate = _finite(float(np.mean(np.abs(np.diff(tau[w_idx], axis=0)))) / dt)
    return {
        "task_rmse_m": _finite(np.sqrt(np.mean(err[window] ** 2))),
        "task_max_error_m": _finite(np.max(err[window])),
        "rmse_window_s": start,
        "orientation_rmse_rad": rot_rmse,
        "orientation_max_error_rad": rot_max,
        "max_abs_torque_nm": _finite(np.max(np.abs(tau))),
        "max_abs_commanded_torque_nm": _finite(np.max(np.abs(tau_cmd))),
        "max_torque_ratio": ratio,
        "saturation_fraction": saturated,
        "torque_rate_nm_s": rate,
        "effort_nm2s": _finite(np.sum(tau[held] ** 2) * dt),
        "effort_minus_gravity_nm2s": _finite(np.sum((tau[held] - gravity[held]) ** 2) * dt),
        "time_in_singular_region_s": float(np.sum(inside[held]) * dt),
        "first_exit_singular_region_s": float(t[out_idx[0]]) if len(out_idx) else None,
        "exit_singular_region_s": last_exit,
        "region_entries": entries,
        "theta_settling_s": None if theta is None else _settling(t, theta, period),
        "min_singularity_measure": _finite(np.min(s)),
        "joint_limit_violation_rad": _largest(joint_limit_excess),
        "diverged": bool(diverged),
    }


def compute_metrics(result) -> dict:
    """The metrics of a :class:`~elregion.sim.SimulationResult`."""
    theta = result.channels.get("theta")
    if theta is None:
        theta = result.channels.get("theta_norm")
    return metrics_from_arrays(
        t=result.t, p=result.p, p_d=result.p_d, tau=result.tau, tau_cmd=result.tau_cmd,
        gravity=result.gravity, s=result.s, rho=result.rho, position_axes=result.position_axes,
        diverged=result.diverged, orientation_error=result.orientation_error, theta=theta,
        period=result.period, joint_limit_excess=getattr(result, "joint_limit_excess", None),
        torque_limit=result.torque_limit,
    )
