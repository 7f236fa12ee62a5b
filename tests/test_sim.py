"""The simulator: RK4 on the true dynamics, held torque, disturbances, divergence, saved runs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from elregion.config import PlantParams, Scenario, TrajectoryParams, load_scenario
from elregion.controllers.base import Controller, Output
from elregion.exceptions import ConfigError, InvalidParameter
from elregion.metrics import metrics_from_arrays
from elregion.sim import build, load_result, save_result, simulate


class _Constant(Controller):
    name = "constant"

    def __init__(self, model, tau, nan_after: float | None = None) -> None:
        super().__init__(model)
        self.value = np.asarray(tau, dtype=float)
        self.nan_after = nan_after

    def compute(self, t, q, dq, ref) -> Output:
        tau = self.value.copy()
        if self.nan_after is not None and t >= self.nan_after:
            tau[:] = np.nan
        return Output(tau=self.saturate(tau), tau_raw=tau)


def _setup(duration=1.0, controller=None, **kw):
    scenario = Scenario(robot="exo2dof", duration=duration, q0=(0.3, 0.8),
                        trajectory=TrajectoryParams(kind="hold"), **kw)
    setup = build(scenario)
    if controller is not None:
        setup.controller = controller(setup.model)
    return setup


def _energy(robot, q, dq) -> float:
    import pinocchio as pin

    kin = pin.computeKineticEnergy(robot.model, robot.data, q, dq)
    pot = pin.computePotentialEnergy(robot.model, robot.data, q)
    return kin + pot


def test_rk4_conserves_energy_of_the_free_arm() -> None:
    setup = _setup(1.0, controller=lambda m: _Constant(m, [0.0, 0.0]))
    r = simulate(setup)
    e = [_energy(setup.robot, q, dq) for q, dq in zip(r.q[::50], r.dq[::50])]
    assert max(e) - min(e) < 1e-6 * max(1.0, abs(e[0]))
    assert np.ptp(r.q[:, 0]) > 0.1  # it really swung


def test_torque_is_held_and_saturated() -> None:
    setup = _setup(0.2, controller=lambda m: _Constant(m, [100.0, -100.0]))
    r = simulate(setup)
    np.testing.assert_allclose(r.tau, np.tile([40.0, -40.0], (len(r.t), 1)))
    np.testing.assert_allclose(r.tau_cmd[:, 0], 100.0)
    m = r.metrics()
    assert m["max_abs_torque_nm"] == 40.0 and m["max_abs_commanded_torque_nm"] == 100.0


def test_non_finite_torque_stops_the_run_and_keeps_the_result() -> None:
    setup = _setup(1.0, controller=lambda m: _Constant(m, [0.0, 0.0], nan_after=0.25))
    r = simulate(setup)
    assert r.diverged and r.diverged_at == pytest.approx(0.25)
    assert len(r.t) == 251 and np.all(np.isfinite(r.q))
    assert r.metrics()["diverged"] is True


def test_result_shapes_and_names() -> None:
    s, _ = load_scenario(None)
    r = simulate(build(dataclasses.replace(s, duration=0.5), "default"))
    k = len(r.t)
    assert k == 501 and r.q.shape == (k, 2) and r.x.shape == (k, 2) and r.p.shape == (k, 3)
    assert r.rho.shape == (k, 2) and r.coefficients.shape == (k, 2)
    assert r.region_kinds == ("external", "internal")
    assert r.region_names == ("q2 = 0", "q2 = π")
    assert r.joint_names == ("q1", "q2") and r.task_axes == ("x", "z")
    assert r.preset == "default" and r.controller == "afrbc"
    np.testing.assert_allclose(r.q[0], [-0.5, 0.05])


def test_same_seed_same_metrics_other_seed_differs() -> None:
    s, _ = load_scenario(None)
    s = dataclasses.replace(s, duration=0.5)
    a = simulate(build(s)).metrics()
    b = simulate(build(s)).metrics()
    c = simulate(build(dataclasses.replace(s, seed=1))).metrics()
    assert a == b
    assert a["task_max_error_m"] != c["task_max_error_m"]


def test_noise_off_makes_seeds_irrelevant() -> None:
    s, _ = load_scenario(None, "ideal")
    s = dataclasses.replace(s, duration=0.3)
    assert simulate(build(s)).metrics() == simulate(build(dataclasses.replace(s, seed=7))).metrics()


def test_external_torque_window_and_friction_act_on_the_plant() -> None:
    kick = PlantParams(tau_ext=(5.0, 0.0), tau_ext_window=(0.1, 0.2))
    free = _setup(0.4, controller=lambda m: _Constant(m, [0.0, 0.0]))
    kicked = _setup(0.4, controller=lambda m: _Constant(m, [0.0, 0.0]), plant=kick)
    a, b = simulate(free), simulate(kicked)
    np.testing.assert_allclose(a.q[:100], b.q[:100])
    assert np.max(np.abs(a.q[-1] - b.q[-1])) > 1e-3
    damped = _setup(0.4, controller=lambda m: _Constant(m, [0.0, 0.0]),
                    plant=PlantParams(viscous=2.0))
    c = simulate(damped)
    assert np.max(np.abs(c.dq[-1])) < np.max(np.abs(a.dq[-1]))


def test_saved_run_round_trips_and_its_metrics_recompute(tmp_path) -> None:
    s, _ = load_scenario(None)
    r = simulate(build(dataclasses.replace(s, duration=0.5), "default"))
    path = tmp_path / "run.npz"
    save_result(r, path)
    back = load_result(path)
    assert back.metrics() == r.metrics()
    data = np.load(path)
    for name in ("t", "q", "dq", "q_d", "x", "x_d", "tau"):
        assert data[name].shape[0] == len(r.t)
    again = metrics_from_arrays(
        t=data["t"], p=data["p"], p_d=data["p_d"], tau=data["tau"], tau_cmd=data["tau_cmd"],
        gravity=data["gravity"], s=data["s"], rho=data["rho"],
        position_axes=data["position_axes"], diverged=False)
    assert again == r.metrics()
    assert not list(tmp_path.glob(".*part*"))


def test_load_result_rejects_other_files(tmp_path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_result(tmp_path / "none.npz")
    other = tmp_path / "other.npz"
    np.savez(other, a=np.zeros(3))
    with pytest.raises(ConfigError, match="not an elregion run"):
        load_result(other)


def test_bad_q0_and_trajectory() -> None:
    with pytest.raises(InvalidParameter, match="q0"):
        build(Scenario(robot="exo2dof", q0=(0.1,)))
    with pytest.raises(InvalidParameter, match="paper51"):
        build(Scenario(robot="ur5", trajectory=TrajectoryParams(kind="paper51")))
    with pytest.raises(InvalidParameter, match="amplitude"):
        build(Scenario(robot="exo2dof", trajectory=TrajectoryParams(amplitude=(0.1, 0.2, 0.3))))


def test_urdf_only_robot_starts_outside_its_singular_regions() -> None:
    # UR5's zero posture is singular (elbow and wrist); the default trajectory moves away.
    setup = build(Scenario(robot="ur5", duration=0.1))
    rho = [r.rho(setup.q0) for r in setup.regions]
    assert min(rho) >= 1.5
