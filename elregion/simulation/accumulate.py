"""The metrics of a run, accumulated over chunks of its samples.

:class:`MetricsAccumulator` is fed consecutive chunks of a run's samples, at the full control
rate, and keeps what the metrics need (sums, extremes, the last sample of each chunk, and for
``theta_settling_s`` one period of Θ̂), never the run itself: the loop of
:mod:`elregion.simulation.loop` streams a long run through it and keeps only every
``log_every``-th sample in memory. :func:`elregion.simulation.metrics.metrics_from_arrays` is
the same computation over one chunk. The metrics are defined in
:mod:`elregion.simulation.metrics`; over several chunks the sums are taken chunk by chunk, so a
metric can differ from the one-chunk figure in its last bits (tested to 1e-9).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["SETTLING_BUFFER_BYTES", "MetricsAccumulator", "theta_channel"]

SETTLING_BUFFER_BYTES = 64 * 2**20
"""At most this much of Θ̂ (one period of it) is kept for ``theta_settling_s`` [bytes]; a run
whose period holds more gets a null settling time."""


def theta_channel(channels: Any) -> np.ndarray | None:
    """The adaptive parameters a controller logs: its ``theta`` channel, else ``theta_norm``."""
    theta = channels.get("theta")
    return channels.get("theta_norm") if theta is None else theta


def _finite(v: float | None) -> float | None:
    return float(v) if v is not None and math.isfinite(v) else None


def _max(a: float, b: float) -> float:
    """Numpy's max of two: NaN if either is NaN."""
    return math.nan if math.isnan(a) or math.isnan(b) else max(a, b)


def _min(a: float, b: float) -> float:
    return math.nan if math.isnan(a) or math.isnan(b) else min(a, b)


class MetricsAccumulator:
    """The metrics of :mod:`elregion.simulation.metrics`, fed chunk by chunk (:meth:`add`).

    Args:
        dt: The control period [s] (0 for a run of one sample).
        start: The window's start [s] (:func:`~elregion.simulation.metrics.window_start` of
            the whole run).
        position_axes: Unit rows of the task's translation axes in the world, shape (mp, 3).
        torque_limit: The applied torque limits [N·m], shape (n,), or None.
        period: Period of the reference [s], or None.
        settling_band: The relative change below which Θ̂ has settled [-].
    """

    def __init__(self, *, dt: float, start: float, position_axes: np.ndarray,
                 torque_limit: np.ndarray | None, period: float | None,
                 settling_band: float) -> None:
        self.dt, self.start = float(dt), float(start)
        self.axes = np.asarray(position_axes, dtype=float)
        self.limit = None if torque_limit is None else np.asarray(torque_limit, dtype=float)
        self.rows = 0
        self.t0 = math.nan
        self._err = [0.0, 0, -math.inf]      # Σ e², count, max over the window
        self._rot: list | None = [0.0, 0, -math.inf]
        self._tau_max = self._cmd_max = -math.inf
        self._ratio = math.nan               # nanmax of |τ_cmd| / limit
        self._at_limit = 0
        self._window_rows = 0
        self._rate = [0.0, 0]                # Σ |Δτ| over the window, count
        self._last_window_tau: np.ndarray | None = None
        judged = None
        if self.limit is not None:
            judged = np.flatnonzero(np.isfinite(self.limit) & (self.limit > 0))
        self._judged = judged
        self._steps: dict[str, Any] | None = None
        self._last_step: np.ndarray | None = None
        self._effort = [0.0, 0.0, 0.0, 0.0]  # Σ τ², Σ (τ − G)², startup, window (held rows)
        self._inside_held = 0
        self._pending: tuple[float, float, bool, bool] | None = None  # the last row's
        self._first_exit: float | None = None
        self._ever_inside = self._ended_inside = False
        self._exit_t = 0.0
        self._prev_inside: bool | None = None
        self._entries = 0
        self._s_min = math.inf
        self._excess: float | None = -math.inf
        self._period = period
        self._band = settling_band
        self._lag = 0
        if period is not None and period > 0 and self.dt > 0:
            self._lag = int(round(period / self.dt))
        self._theta: dict[str, Any] | None = {"t": np.zeros(0), "v": None, "count": 0,
                                              "last": None, "last_t": None, "finite": True}

    # ------------------------------------------------------------------------------- feeding
    def add(self, *, t: np.ndarray, p: np.ndarray, p_d: np.ndarray, tau: np.ndarray,
            tau_cmd: np.ndarray, gravity: np.ndarray, s: np.ndarray, rho: np.ndarray,
            orientation_error: np.ndarray | None = None, theta: np.ndarray | None = None,
            joint_limit_excess: np.ndarray | None = None) -> None:
        """Feed the next consecutive samples.

        The arrays are those of :func:`~elregion.simulation.metrics.metrics_from_arrays`,
        rows = these samples.
        """
        k = len(t)
        if not k:
            return
        if not self.rows:
            self.t0 = float(t[0])
        window = t >= self.start - 1e-9
        self._tracking(p, p_d, orientation_error, window, k)
        self._torques(tau, tau_cmd, window)
        self._efforts(tau, gravity, window)
        self._regions(t, rho, k)
        self._theta_add(t, theta)
        self._s_min = _min(self._s_min, float(np.min(s)))
        if joint_limit_excess is None or self._excess is None:
            self._excess = None
        else:
            values = np.asarray(joint_limit_excess, dtype=float)
            values = values[np.isfinite(values)]
            if values.size:
                self._excess = max(self._excess, float(values.max()))
        self.rows += k

    def _tracking(self, p: np.ndarray, p_d: np.ndarray, rot: np.ndarray | None,
                  window: np.ndarray, k: int) -> None:
        err = np.linalg.norm((p - p_d) @ self.axes.T, axis=1)[window]
        self._err[0] += float(np.sum(err ** 2))
        self._err[1] += len(err)
        if len(err):
            self._err[2] = _max(self._err[2], float(np.max(err)))
        if rot is None or len(rot) != k or self._rot is None:
            self._rot = None
            return
        r = rot[window]
        self._rot[0] += float(np.sum(r ** 2))
        self._rot[1] += len(r)
        if len(r):
            self._rot[2] = _max(self._rot[2], float(np.max(r)))

    def _torques(self, tau: np.ndarray, tau_cmd: np.ndarray, window: np.ndarray) -> None:
        self._tau_max = _max(self._tau_max, float(np.max(np.abs(tau))))
        self._cmd_max = _max(self._cmd_max, float(np.max(np.abs(tau_cmd))))
        limit = self.limit
        if limit is not None and np.all(np.isfinite(limit)):
            share = np.abs(tau_cmd) / limit
            with np.errstate(invalid="ignore"):
                chunk = float(np.nanmax(share)) if np.any(~np.isnan(share)) else math.nan
            self._ratio = float(np.fmax(self._ratio, chunk))
            self._at_limit += int(np.sum(np.any(share[window] >= 1.0 - 1e-9, axis=1)))
        self._window_rows += int(np.sum(window))
        w = tau[window]
        if not len(w):
            return
        if self._last_window_tau is not None:
            w = np.vstack([self._last_window_tau, w])
        self._last_window_tau = w[-1].copy()
        if len(w) < 2:
            return
        steps = np.diff(w, axis=0)
        self._rate[0] += float(np.sum(np.abs(steps)))
        self._rate[1] += steps.size
        self._step_sums(steps)

    def _step_sums(self, steps: np.ndarray) -> None:
        """Per judged joint: Σ|Δτ|, Σ Δτ², Σ Δτ_k Δτ_{k−1}, the first and last Δτ."""
        judged = self._judged
        if judged is None or not judged.size:
            return
        d = steps[:, judged]
        st = self._steps
        if st is None:
            st = self._steps = {"abs": np.zeros(judged.size), "sq": np.zeros(judged.size),
                                "cross": np.zeros(judged.size), "count": 0,
                                "first": d[0].copy(), "finite": True}
        if not np.all(np.isfinite(d)):
            st["finite"] = False
        st["abs"] += np.sum(np.abs(d), axis=0)
        for c in range(judged.size):
            col = d[:, c]
            st["sq"][c] += float(np.dot(col, col))
            st["cross"][c] += float(np.dot(col[1:], col[:-1]))
        if self._last_step is not None:
            st["cross"] += self._last_step * d[0]
        st["count"] += len(d)
        self._last_step = d[-1].copy()

    def _efforts(self, tau: np.ndarray, gravity: np.ndarray, window: np.ndarray) -> None:
        """The held samples (all but the run's last: each torque acts for one period)."""
        dt = self.dt
        self._hold_pending()  # the previous chunk's last row: not the run's last after all
        body = slice(0, len(tau) - 1)
        diff = tau - gravity
        beyond_rows = np.sum(diff[body] ** 2, axis=1) * dt
        self._effort[0] += float(np.sum(tau[body] ** 2) * dt)
        self._effort[1] += float(np.sum(diff[body] ** 2) * dt)
        self._effort[2] += float(np.sum(beyond_rows[~window[body]]))
        self._effort[3] += float(np.sum(beyond_rows[window[body]]))
        self._pending = (float(np.sum(tau[-1] ** 2) * dt), float(np.sum(diff[-1] ** 2) * dt),
                         bool(window[-1]), False)

    def _hold_pending(self) -> None:
        """Count the pending row (the last one fed) as a held sample."""
        if self._pending is None:
            return
        sq, beyond, in_window, inside = self._pending
        self._effort[0] += sq
        self._effort[1] += beyond
        self._effort[3 if in_window else 2] += beyond
        self._inside_held += int(inside)
        self._pending = None

    def _regions(self, t: np.ndarray, rho: np.ndarray, k: int) -> None:
        inside = np.any(rho < 1.0, axis=1) if rho.shape[1] else np.zeros(k, dtype=bool)
        # The held rows of the chunk (all but its last, which is pending: see _efforts).
        self._inside_held += int(np.sum(inside[:-1]))
        if self._pending is not None:
            self._pending = (*self._pending[:3], bool(inside[-1]))
        if self._first_exit is None:
            outside = np.flatnonzero(~inside)
            if len(outside):
                self._first_exit = float(t[outside[0]])
        previous = np.concatenate([[self._prev_inside], inside[:-1]]) \
            if self._prev_inside is not None else None
        if previous is None:
            self._entries += int(np.sum(inside[1:] & ~inside[:-1])) if k > 1 else 0
        else:
            self._entries += int(np.sum(inside & ~previous.astype(bool)))
        self._prev_inside = bool(inside[-1])
        in_idx = np.flatnonzero(inside)
        if len(in_idx):
            self._ever_inside = True
            last = int(in_idx[-1])
            self._ended_inside = last == k - 1
            if not self._ended_inside:
                self._exit_t = float(t[last + 1])
        elif self._ended_inside:
            self._ended_inside = False
            self._exit_t = float(t[0])

    def _theta_add(self, t: np.ndarray, theta: np.ndarray | None) -> None:
        th = self._theta
        if th is None:
            return
        if theta is None:
            self._theta = None
            return
        values = np.asarray(theta, dtype=float).reshape(len(t), -1)
        lag = self._lag
        if lag <= 0 or lag * values.shape[1] * 8 > SETTLING_BUFFER_BYTES:
            self._theta = None
            return
        if not np.all(np.isfinite(values)):
            th["finite"] = False
        before = self.rows - len(th["t"])  # the run's index of the buffer's first row
        v = values if th["v"] is None else np.vstack([th["v"], values])
        times = np.concatenate([th["t"], t])
        if len(v) > lag:
            later, earlier = v[lag:], v[:-lag]
            change = np.linalg.norm(later - earlier, axis=1)
            size = np.linalg.norm(later, axis=1)
            relative = np.where(size > 1e-12, change / np.maximum(size, 1e-300), 0.0)
            above = np.flatnonzero(relative >= self._band)
            th["count"] += len(relative)
            if len(above):
                i = int(above[-1])
                th["last"] = before + i
                th["last_t"] = float(times[i + 1])
        th["v"], th["t"] = v[-lag:].copy(), times[-lag:].copy()

    # ------------------------------------------------------------------------------ the result
    def finish(self, diverged: bool) -> dict:
        """The metrics of the samples fed so far (:data:`~elregion.simulation.metrics.METRICS`)."""
        k, dt = self.rows, self.dt
        if k == 1:  # a run of one sample holds it
            self._hold_pending()
        err_sum, err_n, err_max = self._err
        rot_rmse = rot_max = None
        if self._rot is not None:
            rot_rmse = _finite(math.sqrt(self._rot[0] / self._rot[1])) if self._rot[1] else None
            rot_max = _finite(self._rot[2]) if self._rot[1] else None
        ratio = saturated = None
        if self.limit is not None and np.all(np.isfinite(self.limit)) and k:
            ratio = _finite(self._ratio)
            saturated = self._at_limit / self._window_rows if self._window_rows else None
        rate = None
        if dt > 0 and self._rate[1]:
            rate = _finite(self._rate[0] / self._rate[1] / dt)
        step_ratio, sweeps, alternation = self._step_figures()
        last_exit: float | None
        if not self._ever_inside:
            last_exit = 0.0
        else:
            last_exit = None if self._ended_inside else self._exit_t
        return {
            "task_rmse_m": _finite(math.sqrt(err_sum / err_n)) if err_n else None,
            "task_max_error_m": _finite(err_max) if err_n else None,
            "rmse_window_s": self.start,
            "orientation_rmse_rad": rot_rmse,
            "orientation_max_error_rad": rot_max,
            "max_abs_torque_nm": _finite(self._tau_max),
            "max_abs_commanded_torque_nm": _finite(self._cmd_max),
            "max_torque_ratio": ratio,
            "saturation_fraction": saturated,
            "torque_rate_nm_s": rate,
            "torque_step_ratio": _finite(step_ratio),
            "torque_range_sweeps": _finite(sweeps),
            "torque_alternation": _finite(alternation),
            "effort_nm2s": _finite(self._effort[0]),
            "effort_minus_gravity_nm2s": _finite(self._effort[1]),
            "effort_minus_gravity_startup_nm2s": _finite(self._effort[2]),
            "effort_minus_gravity_window_nm2s": _finite(self._effort[3]),
            "time_in_singular_region_s": float(self._inside_held * dt),
            "first_exit_singular_region_s": self._first_exit,
            "exit_singular_region_s": last_exit,
            "region_entries": self._entries,
            "theta_settling_s": self._settling(),
            "min_singularity_measure": _finite(self._s_min),
            "joint_limit_violation_rad": None if self._excess is None else
            (0.0 if self._excess == -math.inf else self._excess),
            "diverged": bool(diverged),
        }

    def _step_figures(self) -> tuple[float | None, float | None, float | None]:
        """``torque_step_ratio``, ``torque_range_sweeps``, ``torque_alternation``."""
        st, judged = self._steps, self._judged
        # The window needs three samples (two steps) to be judged.
        if st is None or judged is None or st["count"] < 2 or not st["finite"]:
            return None, None, None
        limit = self.limit[judged]  # type: ignore[index]
        ratio = st["abs"] / st["count"] / limit
        j = int(np.argmax(ratio))
        later = max(st["sq"][j] - st["first"][j] ** 2, 0.0)   # Σ over Δτ_1 …
        earlier = max(st["sq"][j] - self._last_step[j] ** 2, 0.0)  # type: ignore[index]
        power = math.sqrt(later * earlier)
        alternation = -float(st["cross"][j]) / power if power > 0 else None
        sweeps = float(st["abs"][j]) / (2.0 * float(limit[j]))
        return float(ratio[j]), sweeps, alternation

    def _settling(self) -> float | None:
        th, k, lag = self._theta, self.rows, self._lag
        if th is None or self._period is None or not self._period > 0 or k < 3:
            return None
        if lag <= 0 or lag >= k or not th["finite"]:
            return None
        if th["last"] is None:
            return self.t0
        if th["last"] == th["count"] - 1:
            return None  # still changing at the end
        return th["last_t"]
