"""The metrics of a run, from its arrays alone (synthetic runs with known answers)."""

from __future__ import annotations

import numpy as np
import pytest

from elregion.metrics import METRICS, metrics_from_arrays


def _arrays(k: int = 10001, dt: float = 1e-3, **over):
    t = np.arange(k) * dt
    base = dict(t=t, p=np.zeros((k, 3)), p_d=np.zeros((k, 3)), tau=np.ones((k, 2)),
                tau_cmd=np.ones((k, 2)), gravity=np.zeros((k, 2)), s=np.ones(k),
                rho=np.full((k, 1), 2.0), position_axes=np.eye(3)[[0, 2]], diverged=False)
    base.update(over)
    return base


def test_keys_are_the_documented_ones() -> None:
    assert tuple(metrics_from_arrays(**_arrays())) == METRICS


def test_rmse_and_max_error_over_the_window_along_the_task_axes() -> None:
    a = _arrays()
    p = a["p"].copy()
    p[:, 0] = np.where(a["t"] >= 5.0, 0.003, 1.0)  # large error before the window only
    p[:, 1] = 10.0  # off the task axes (x, z): not counted
    m = metrics_from_arrays(**{**a, "p": p})
    assert m["task_rmse_m"] == pytest.approx(0.003) and m["task_max_error_m"] == pytest.approx(
        0.003)


def test_effort_torques_and_singularity_measure() -> None:
    a = _arrays(k=1001)
    tau = np.full((1001, 2), 2.0)
    cmd = tau.copy()
    cmd[10, 1] = -7.0
    g = np.full((1001, 2), 1.0)
    s = np.linspace(1.0, 0.5, 1001)
    m = metrics_from_arrays(**{**a, "tau": tau, "tau_cmd": cmd, "gravity": g, "s": s})
    assert m["effort_nm2s"] == pytest.approx(8.0 * 1.0)  # ‖τ‖² = 8 for 1 s
    assert m["effort_minus_gravity_nm2s"] == pytest.approx(2.0 * 1.0)
    assert m["max_abs_torque_nm"] == 2.0 and m["max_abs_commanded_torque_nm"] == 7.0
    assert m["min_singularity_measure"] == pytest.approx(0.5)


def test_time_in_regions_exits_and_entries() -> None:
    a = _arrays(k=1001)
    rho = np.full((1001, 1), 2.0)
    rho[:100] = 0.5  # inside for 0.1 s at the start
    m = metrics_from_arrays(**{**a, "rho": rho})
    assert m["time_in_singular_region_s"] == pytest.approx(0.1)
    assert m["first_exit_singular_region_s"] == pytest.approx(0.1)
    assert m["exit_singular_region_s"] == pytest.approx(0.1) and m["region_entries"] == 0
    # It comes back three times: the first exit hides that, the last exit and entries do not.
    for start in (300, 500, 860):
        rho[start:start + 8] = 0.9
    m = metrics_from_arrays(**{**a, "rho": rho})
    assert m["first_exit_singular_region_s"] == pytest.approx(0.1)
    assert m["exit_singular_region_s"] == pytest.approx(0.868) and m["region_entries"] == 3
    never = metrics_from_arrays(**{**a, "rho": np.full((1001, 1), 0.5)})
    assert never["first_exit_singular_region_s"] is None
    assert never["exit_singular_region_s"] is None
    outside = metrics_from_arrays(**a)
    assert outside["exit_singular_region_s"] == 0.0 and outside["region_entries"] == 0


def test_the_window_of_a_short_run_is_its_second_half_and_says_so() -> None:
    long = metrics_from_arrays(**_arrays(k=20001))
    assert long["rmse_window_s"] == 5.0
    a = _arrays(k=4001)  # a 4 s run
    p = a["p"].copy()
    p[:, 0] = np.where(a["t"] >= 2.0, 0.001, 0.5)
    m = metrics_from_arrays(**{**a, "p": p})
    assert m["rmse_window_s"] == pytest.approx(2.0) and m["task_rmse_m"] == pytest.approx(0.001)


def test_torque_rate_is_the_mean_change_per_second_over_the_window() -> None:
    a = _arrays(k=20001)
    tau = np.zeros((20001, 2))
    tau[:, 0] = np.where(np.arange(20001) % 2, 1.0, -1.0)  # ±1 N·m every sample on joint 1
    m = metrics_from_arrays(**{**a, "tau": tau})
    assert m["torque_rate_nm_s"] == pytest.approx(2.0 / 1e-3 / 2)  # joint 2 is still
    smooth = metrics_from_arrays(**{**a, "tau": np.tile(np.sin(a["t"])[:, None], (1, 2))})
    assert smooth["torque_rate_nm_s"] == pytest.approx(
        np.mean(np.abs(np.cos(a["t"][a["t"] >= 5.0]))), rel=1e-3)


def test_theta_settling_from_period_to_period_change() -> None:
    a = _arrays(k=30001)
    t = a["t"]
    theta = np.stack([1.0 - np.exp(-t / 2.0), 2.0 + 0 * t], axis=1)  # settles like e^(-t/2)
    m = metrics_from_arrays(**a, theta=theta, period=5.0)
    # change over T: e^{-t/2}(1 − e^{-T/2}) / ‖Θ(t+T)‖ < 5 %: from t ≈ 3.1 s here
    rel = np.exp(-t / 2) * (1 - np.exp(-2.5)) / np.hypot(1 - np.exp(-(t + 5) / 2), 2.0)
    expected = t[np.flatnonzero(rel >= 0.05)[-1] + 1]
    assert m["theta_settling_s"] == pytest.approx(expected, abs=2e-3)
    assert metrics_from_arrays(**a, theta=theta, period=None)["theta_settling_s"] is None
    drifting = np.stack([t, 0 * t], axis=1)
    assert metrics_from_arrays(**a, theta=drifting, period=5.0)["theta_settling_s"] is None


def test_orientation_and_divergence() -> None:
    a = _arrays()
    rot = np.where(a["t"] >= 5.0, 0.02, 3.0)
    m = metrics_from_arrays(**a, orientation_error=rot)
    assert m["orientation_rmse_rad"] == pytest.approx(0.02)
    assert m["orientation_max_error_rad"] == pytest.approx(0.02)
    assert metrics_from_arrays(**a)["orientation_rmse_rad"] is None
    p = a["p"].copy()
    p[-1] = np.nan
    broken = metrics_from_arrays(**{**a, "p": p, "diverged": True})
    assert broken["diverged"] is True and broken["task_rmse_m"] is None
