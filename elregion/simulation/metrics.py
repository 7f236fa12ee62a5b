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
* ``max_torque_ratio`` — the largest |τ_cmd,j| / limit_j over the *whole* run (null without
  finite limits): above 1, the law asked for more than the arm has;
  ``saturation_fraction`` — the share of the window's samples in which some joint's applied
  torque is at its limit (its command at or beyond it): a torque pinned at the limit shows here;
* ``torque_rate_nm_s`` — mean |Δτ_j|/Δt of the applied torque over the window and the joints:
  what shakes a real arm (measurement noise amplified by the law shows up here);
* ``torque_step_ratio`` — the same per joint, as a share of the joint's limit per sample:
  max_j mean |Δτ_j| / limit_j over the window [-], i.e. torque rate_j · Δt / limit_j (over the
  joints with a finite limit; null without any). 0.01 is a torque that moves on average 1 % of
  its limit at every sample (400 N·m/s on a 40 N·m joint at 1 kHz);
* ``torque_range_sweeps`` — of that joint, how often its torque travelled its whole range over
  the window: Σ |Δτ_j| / (2·limit_j) [-] (a torque that chatters sweeps it many times; the
  single ramp of a short run's transient less than once);
* ``torque_alternation`` — of that joint, minus the lag-one correlation of its per-sample
  changes over the window, −Σ Δτ_k Δτ_{k−1} / √(Σ Δτ_k² · Σ Δτ_{k−1}²) [-]: 1 for a torque
  that alternates between two values every sample (a limit cycle at the loop rate), ½ for
  white noise, near −1 for a smooth torque (null when the torque does not change);
* ``effort_nm2s`` — ∫‖τ‖² dt; ``effort_minus_gravity_nm2s`` — ∫‖τ − G(q)‖² dt over the whole
  run, split into ``effort_minus_gravity_startup_nm2s`` (before the window: the start-up
  transient) and ``effort_minus_gravity_window_nm2s`` (over the window, where the RMSE is
  taken: the figure to compare controllers by);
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

The *status* of a run is decided from these metrics alone by one rule, :func:`run_status`,
which ``simulate``, ``compare``, ``sweep`` (its ``tracking`` column), ``zoo`` and
``region_tuned`` share. Its statuses, most severe first (a run gets the first that holds; its
reasons list every one that holds):

* ``diverged`` — the run was stopped by a non-finite or runaway state;
* ``failed_to_track`` — over the window, the position RMSE is above
  :data:`POSITION_RMSE_LIMIT_M` (20 mm), a pose task's orientation RMSE above
  :data:`ORIENTATION_RMSE_LIMIT_RAD` (0.2 rad), or there is no finite RMSE;
* ``saturated`` — some joint's *command* went over its limit at any sample of the run
  (``max_torque_ratio`` > 1: the law asked for torque the arm does not have; the whole run,
  because the start-up is where laws blow up near a singularity), or the applied torque sat at
  a limit in more than :data:`SATURATION_FRACTION_LIMIT` (1 %) of the window's samples;
* ``chattering`` — some joint's torque moves on average more than
  :data:`CHATTER_STEP_RATIO` (1 %) of its limit per sample over the window
  (``torque_step_ratio``): a torque rate above limit_j / (100 Δt), 400 N·m/s for the
  exoskeleton's 40 N·m at 1 kHz (see :data:`CHATTER_STEP_RATIO` for why), and travels more
  than its whole range there (``torque_range_sweeps`` > 1: back and forth, not the one ramp of
  a short run's start-up, which a 0.2 s run's window of 0.1 s can hold);
* ``ok`` — none of these.

A joint without a finite limit is judged neither for saturation nor for chatter.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from elregion.parsing import finite_number
from elregion.simulation.accumulate import MetricsAccumulator, theta_channel

__all__ = ["CHATTER_STEP_RATIO", "COMMAND_RATIO_TOLERANCE", "INTEGER_METRICS", "METRICS",
           "ORIENTATION_RMSE_LIMIT_RAD", "POSITION_RMSE_LIMIT_M", "RMSE_WINDOW_START_S",
           "SATURATION_FRACTION_LIMIT", "SETTLING_BAND", "STATUSES", "RunStatus",
           "compute_metrics", "metrics_from_arrays", "run_status", "window_start"]

RMSE_WINDOW_START_S = 5.0
SETTLING_BAND = 0.05

STATUSES = ("ok", "chattering", "saturated", "failed_to_track", "diverged")
"""The statuses of :func:`run_status`, from the best to the most severe."""
POSITION_RMSE_LIMIT_M = 0.020
"""Position RMSE over the window above which a run failed to track [m]."""
ORIENTATION_RMSE_LIMIT_RAD = 0.2
"""Orientation RMSE (pose tasks) over the window above which a run failed to track [rad]."""
SATURATION_FRACTION_LIMIT = 0.01
"""Share of the window's samples with a joint's applied torque at its limit above which a run is
``saturated`` [-]: a touch of the limit is allowed, a torque pinned there (150 ms of a 15 s
window) is not."""
COMMAND_RATIO_TOLERANCE = 1e-9
"""A command is over its limit when |τ_cmd,j| > limit_j · (1 + this) [-]: a law that clips its
own command to the limit (ratio exactly 1) is not over it."""
CHATTER_STEP_RATIO = 0.01
"""Mean per-sample torque change, as a share of the joint's limit, above which a run is
``chattering`` [-].

Why this form: a torque rate means something only against the arm's own torque scale (its
limit) and the loop's own time (its sample), so the rule judges rate_j · Δt / limit_j, the same
statement on every arm and at every loop rate. At a loop of 1 kHz what a tracking law needs is
far below it (a full-limit sinusoid at f moves 4·f·Δt of the limit per sample: 0.05 % at the
exoskeleton reference's 0.13 Hz), and what makes the per-sample change large, amplified sensor
noise and limit cycles, acts sample by sample, so its share per sample is the measure of it.
The factor 1 % (the torque travels its whole limit every 100 samples on average; 400 N·m/s for
40 N·m at 1 kHz) is a choice, between what the documented results measure: the noise-driven
torques of every bundled controller (``torque_alternation`` ≈ ½) move at most 0.78 % of the
limit per sample (the servo baseline on TIAGo; on the UR5 ``elbow`` 0.59 %; AFRBC on the
exoskeleton 0.024 %), the limit cycles 1.4–3.4 % (the exoskeleton with its model 20 % light
2.6 %, alternating every sample; the fixed law with 3 samples of delay 3.4 %; AFRBC on the UR5
with 2 samples 1.4 %; the untuned ``region`` law on the UR5 pose tasks 1.5–2.8 %)."""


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
    "torque_step_ratio",
    "torque_range_sweeps",
    "torque_alternation",
    "effort_nm2s",
    "effort_minus_gravity_nm2s",
    "effort_minus_gravity_startup_nm2s",
    "effort_minus_gravity_window_nm2s",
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


def window_start(t: np.ndarray) -> float:
    """Start of the evaluation window [s]: 5 s, or half of a run shorter than 10 s."""
    if len(t) == 0:
        return 0.0
    span = float(t[-1] - t[0])
    if span >= 2 * RMSE_WINDOW_START_S:
        return float(t[0]) + RMSE_WINDOW_START_S
    return float(t[0]) + 0.5 * span


def metrics_from_arrays(*, t: np.ndarray, p: np.ndarray, p_d: np.ndarray, tau: np.ndarray,
                        tau_cmd: np.ndarray, gravity: np.ndarray, s: np.ndarray, rho: np.ndarray,
                        position_axes: np.ndarray, diverged: bool,
                        orientation_error: np.ndarray | None = None,
                        theta: np.ndarray | None = None,
                        period: float | None = None,
                        joint_limit_excess: np.ndarray | None = None,
                        torque_limit: np.ndarray | None = None) -> dict:
    """The metrics from the logged arrays (see the module docstring).

    The arrays are one chunk of :class:`~elregion.simulation.accumulate.MetricsAccumulator`.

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
    acc = MetricsAccumulator(dt=float(t[1] - t[0]) if k > 1 else 0.0, start=window_start(t),
                             position_axes=position_axes, torque_limit=torque_limit,
                             period=period, settling_band=SETTLING_BAND)
    acc.add(t=t, p=p, p_d=p_d, tau=tau, tau_cmd=tau_cmd, gravity=gravity, s=s, rho=rho,
            orientation_error=orientation_error, theta=theta,
            joint_limit_excess=joint_limit_excess)
    return acc.finish(diverged)


def compute_metrics(result) -> dict:
    """The metrics of a :class:`~elregion.simulation.loop.SimulationResult`."""
    theta = theta_channel(result.channels)
    return metrics_from_arrays(
        t=result.t, p=result.p, p_d=result.p_d, tau=result.tau, tau_cmd=result.tau_cmd,
        gravity=result.gravity, s=result.s, rho=result.rho, position_axes=result.position_axes,
        diverged=result.diverged, orientation_error=result.orientation_error, theta=theta,
        period=result.period, joint_limit_excess=getattr(result, "joint_limit_excess", None),
        torque_limit=result.torque_limit,
    )


# ----------------------------------------------------------------------------- the status
@dataclass(frozen=True)
class RunStatus:
    """The status of a run (:func:`run_status`) and why.

    Attributes:
        status: One of :data:`STATUSES`.
        reasons: Every rule that holds, the most severe first (empty for ``ok``).
    """

    status: str
    reasons: tuple[str, ...] = ()

    @property
    def reason(self) -> str:
        """The reasons as one line (empty for ``ok``)."""
        return "; ".join(self.reasons)


def run_status(metrics: Mapping[str, Any], *, pose: bool | None = None) -> RunStatus:
    """The status of a run from its metrics alone: the one rule of the module docstring.

    Args:
        metrics: The run's metrics (:func:`metrics_from_arrays`; a missing one is None and its
            rule is not applied, except the RMSE: without a finite one nothing shows that the
            run tracked).
        pose: A pose task (its orientation RMSE counts); None: a pose task when the metrics
            carry an orientation RMSE.

    Returns:
        The status and every reason that holds, the most severe first.
    """
    if pose is None:
        pose = metrics.get("orientation_rmse_rad") is not None
    found: dict[str, list[str]] = {s: [] for s in STATUSES}
    if metrics.get("diverged") is True:
        found["diverged"].append("the run diverged")
    rmse = finite_number(metrics.get("task_rmse_m"))
    if rmse is None:
        found["failed_to_track"].append("no finite position RMSE")
    elif rmse > POSITION_RMSE_LIMIT_M:
        found["failed_to_track"].append(
            f"position RMSE {rmse * 1e3:.3g} mm > {POSITION_RMSE_LIMIT_M * 1e3:g} mm")
    if pose:
        rot = finite_number(metrics.get("orientation_rmse_rad"))
        if rot is None:
            found["failed_to_track"].append("no finite orientation RMSE")
        elif rot > ORIENTATION_RMSE_LIMIT_RAD:
            found["failed_to_track"].append(
                f"orientation RMSE {rot:.3g} rad > {ORIENTATION_RMSE_LIMIT_RAD:g} rad")
    ratio = finite_number(metrics.get("max_torque_ratio"))
    if ratio is not None and ratio > 1.0 + COMMAND_RATIO_TOLERANCE:
        found["saturated"].append(f"commanded torque up to {ratio:.3g}× a joint's limit")
    fraction = finite_number(metrics.get("saturation_fraction"))
    if fraction is not None and fraction > SATURATION_FRACTION_LIMIT:
        found["saturated"].append(f"torque at its limit in {fraction:.2%} of the window's "
                                  f"samples > {SATURATION_FRACTION_LIMIT:.0%}")
    step = finite_number(metrics.get("torque_step_ratio"))
    sweeps = finite_number(metrics.get("torque_range_sweeps"))
    if step is not None and step > CHATTER_STEP_RATIO and (sweeps is None or sweeps > 1.0):
        rate = finite_number(metrics.get("torque_rate_nm_s"))
        alternation = finite_number(metrics.get("torque_alternation"))
        detail = [f"mean rate {rate:.4g} N·m/s"] if rate is not None else []
        if sweeps is not None:
            detail.append(f"{sweeps:.3g} sweeps of its range")
        if alternation is not None and alternation >= 0.9:  # the wording only
            detail.append("alternating every sample")
        found["chattering"].append(
            f"torque moves {step:.2%} of a joint's limit per sample > {CHATTER_STEP_RATIO:.0%}"
            + (f" ({', '.join(detail)})" if detail else ""))
    reasons = tuple(r for s in reversed(STATUSES) for r in found[s])
    worst = next((s for s in reversed(STATUSES) if found[s]), "ok")
    return RunStatus(worst, reasons)
