"""The status of one zoo or sweep run: the one rule of :mod:`elregion.simulation.metrics`.

A run the sweep engine finished (``ok``) gets the status of the one rule every command shares
(:mod:`elregion.simulation.metrics`): ``ok``, ``chattering``, ``saturated``, ``failed_to_track`` or
``diverged``, decided from its metrics alone. ``diverged`` and ``failed`` (an error, with its
message) are the engine's statuses, kept. Every function here is pure: metrics in, status out.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from elregion.parsing import finite_number
from elregion.simulation.metrics import (
    CHATTER_STEP_RATIO,
    ORIENTATION_RMSE_LIMIT_RAD,
    POSITION_RMSE_LIMIT_M,
    SATURATION_FRACTION_LIMIT,
)
from elregion.simulation.metrics import STATUSES as RUN_STATUSES
from elregion.simulation.metrics import run_status as _rule

__all__ = ["CHATTER_STEP_RATIO", "ORIENTATION_RMSE_LIMIT_RAD", "POSITION_RMSE_LIMIT_M",
           "SATURATION_FRACTION_LIMIT", "STATUSES", "run_status", "torque_ratio"]

STATUSES = (*RUN_STATUSES, "failed")
"""A zoo or sweep run's statuses: those of the rule, and ``failed`` (the run raised)."""


def torque_ratio(max_commanded_nm: float | None, effort_limit_nm: Sequence[float]) -> float | None:
    """The largest commanded |τ| over the largest effort limit [-].

    A lower bound of max_j max_t |τ_j(t)|/limit_j: the joint that commanded the most has a limit
    no larger than the largest one. None without a commanded torque, or when some joint has no
    limit (inf): the largest |τ| may then be that joint's, which no limit bounds.
    """
    value = finite_number(max_commanded_nm)
    limits = np.asarray(effort_limit_nm, dtype=float)
    if value is None or not limits.size or not np.all(np.isfinite(limits) & (limits > 0)):
        return None
    return value / float(limits.max())


def run_status(engine_status: str, metrics: Mapping[str, Any],
               effort_limit_nm: Sequence[float] | None = None, *, pose: bool,
               saturation_fraction: float | None = None) -> tuple[str, str]:
    """The status of one finished run, and why (empty for ``ok``).

    Args:
        engine_status: The sweep row's status: ``ok`` (finished), ``diverged`` or ``failed``.
        metrics: The row's metrics (:data:`elregion.simulation.metrics.METRICS`; missing ones are
        None).
        effort_limit_nm: Not read: the metrics carry the limits' effect (``max_torque_ratio``,
            ``saturation_fraction``, ``torque_step_ratio``). Kept for the callers.
        pose: A pose task (its orientation RMSE counts).
        saturation_fraction: Not read (the metric of that name is).

    Returns:
        ``(status, reason)``, status one of :data:`STATUSES`.
    """
    del effort_limit_nm, saturation_fraction  # the metrics carry them
    if engine_status in ("diverged", "failed"):
        return engine_status, ""
    decided = _rule(metrics, pose=pose)
    return decided.status, decided.reason
