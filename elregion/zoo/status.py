"""The status of one zoo run: ``ok``, ``failed_to_track``, ``diverged`` or ``failed``.

A run the sweep engine finished (``ok``) is ``ok`` in the zoo only if it tracked. It is
``failed_to_track`` when, over the metrics' window (t ≥ 5 s, or a short run's second half):

* the position RMSE is above :data:`POSITION_RMSE_LIMIT_M` (20 mm), or
* the orientation RMSE of a pose task is above :data:`ORIENTATION_RMSE_LIMIT_RAD` (0.2 rad,
  11.5°), or
* the torque is pinned at the limits: the metric ``saturation_fraction`` (the share of the
  window's samples in which some joint's commanded torque is at or beyond its limit) is above
  :data:`SATURATION_FRACTION_LIMIT` (5 %). A row without that metric (a CSV written before it
  existed) falls back on the largest commanded |τ|: pinned when it reached
  :data:`TORQUE_RATIO_LIMIT` (2) times the largest effort limit of the robot. A robot with a
  joint that has no limit in its URDF (inf) has no saturation fraction and is not flagged;
* or an error is missing (no finite RMSE: nothing shows that it tracked).

``diverged`` and ``failed`` (an error, with its message) are the engine's statuses, kept.
Every function here is pure: metrics in, status out.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["ORIENTATION_RMSE_LIMIT_RAD", "POSITION_RMSE_LIMIT_M", "SATURATION_FRACTION_LIMIT",
           "STATUSES", "TORQUE_RATIO_LIMIT", "run_status", "torque_ratio"]

POSITION_RMSE_LIMIT_M = 0.020
ORIENTATION_RMSE_LIMIT_RAD = 0.2
SATURATION_FRACTION_LIMIT = 0.05
TORQUE_RATIO_LIMIT = 2.0
STATUSES = ("ok", "failed_to_track", "diverged", "failed")


def _number(value: Any) -> float | None:
    if value is None or isinstance(value, bool):
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def torque_ratio(max_commanded_nm: float | None, effort_limit_nm: Sequence[float]) -> float | None:
    """The largest commanded |τ| over the largest effort limit [-].

    A lower bound of max_j max_t |τ_j(t)|/limit_j: the joint that commanded the most has a limit
    no larger than the largest one. None without a commanded torque, or when some joint has no
    limit (inf): the largest |τ| may then be that joint's, which no limit bounds.
    """
    value = _number(max_commanded_nm)
    limits = np.asarray(effort_limit_nm, dtype=float)
    if value is None or not limits.size or not np.all(np.isfinite(limits) & (limits > 0)):
        return None
    return value / float(limits.max())


def run_status(engine_status: str, metrics: Mapping[str, Any], effort_limit_nm: Sequence[float],
               *, pose: bool, saturation_fraction: float | None = None) -> tuple[str, str]:
    """The zoo status of one run, and why (empty for ``ok``).

    Args:
        engine_status: The sweep row's status: ``ok``, ``diverged`` or ``failed``.
        metrics: The row's metrics (:data:`elregion.metrics.METRICS`; missing ones are None).
        effort_limit_nm: The robot's torque limits [N·m], shape (n,) (inf: none).
        pose: A pose task (its orientation RMSE counts).
        saturation_fraction: Share of the window's samples with some joint at its torque limit
            [-], if known; None: the torque-ratio stand-in (module docstring).

    Returns:
        ``(status, reason)``, status one of :data:`STATUSES`.
    """
    if engine_status in ("diverged", "failed"):
        return engine_status, ""
    reasons = []
    rmse = _number(metrics.get("task_rmse_m"))
    if rmse is None:
        reasons.append("no finite position RMSE")
    elif rmse > POSITION_RMSE_LIMIT_M:
        reasons.append(f"position RMSE {rmse * 1e3:.3g} mm > {POSITION_RMSE_LIMIT_M * 1e3:g} mm")
    if pose:
        rot = _number(metrics.get("orientation_rmse_rad"))
        if rot is None:
            reasons.append("no finite orientation RMSE")
        elif rot > ORIENTATION_RMSE_LIMIT_RAD:
            reasons.append(f"orientation RMSE {rot:.3g} rad > {ORIENTATION_RMSE_LIMIT_RAD:g} rad")
    fraction = _number(saturation_fraction)
    if fraction is not None:
        if fraction > SATURATION_FRACTION_LIMIT:
            reasons.append(f"torque at its limit in {fraction:.0%} of the samples > "
                           f"{SATURATION_FRACTION_LIMIT:.0%}")
    else:
        ratio = torque_ratio(metrics.get("max_abs_commanded_torque_nm"), effort_limit_nm)
        if ratio is not None and ratio >= TORQUE_RATIO_LIMIT:
            reasons.append(f"commanded |τ| {metrics['max_abs_commanded_torque_nm']:.4g} N·m = "
                           f"{ratio:.3g}× the largest limit (≥ {TORQUE_RATIO_LIMIT:g}×)")
    if reasons:
        return "failed_to_track", "; ".join(reasons)
    return "ok", ""
