"""The simulator: RK4 on the true dynamics, held torque, disturbances, divergence, saved runs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from elregion.controllers.base import Channel, Controller, Output
from elregion.scenario.config import PlantParams, Scenario, TrajectoryParams
from elregion.simulation.loop import simulate
from tests.conftest import scenario


class _Constant(Controller):
    """A constant torque; it logs its own sample count through the state (a counter)."""

    name = "constant"

    def __init__(self, model, tau, nan_after: float | None = None) -> None:
        super().__init__(model)
        self.value = np.asarray(tau, dtype=float)
        self.nan_after = nan_after

    @property
    def channels(self):
        return {"count": Channel((), "-", "samples seen before this one"),
                "twice": Channel((2,), "N·m", "twice the torque", ("a", "b"))}

    def initial_state(self):
        return 0

    def compute(self, t, q, dq, state, ref=None) -> Output:
        tau = self.value.copy()
        if self.nan_after is not None and t >= self.nan_after:
            tau[:] = np.nan
        return Output(tau=self.saturate(tau), tau_raw=tau,
                      log={"count": state, "twice": 2 * tau, "undeclared": 1.0})

    def advance(self, state, out, dt):
        return state + 1


@pytest.fixture(scope="module")
def hold(build):
    def _setup(duration=1.0, controller=None, **kw):
        sc = Scenario(robot="exo2dof", duration=duration, q0=(0.3, 0.8),
                      trajectory=TrajectoryParams(kind="hold"), **kw)
        setup = build(sc)
        if controller is not None:
            setup = dataclasses.replace(setup, controller=controller(setup.model))
        return setup

    return _setup


def _energy(robot, q, dq) -> float:
    import pinocchio as pin

    kin = pin.computeKineticEnergy(robot.model, robot.data, q, dq)
    pot = pin.computePotentialEnergy(robot.model, robot.data, q)
    return kin + pot


def test_rk4_conserves_energy_of_the_free_arm(hold) -> None:
    # Without the stops: the free arm swings through q2 = ±π, its limits.
    setup = hold(1.0, controller=lambda m: _Constant(m, [0.0, 0.0]),
                 plant=PlantParams(joint_limits=False))
    r = simulate(setup)
    e = [_energy(setup.robot, q, dq) for q, dq in zip(r.q[::50], r.dq[::50])]
    assert max(e) - min(e) < 1e-6 * max(1.0, abs(e[0]))
    assert np.ptp(r.q[:, 0]) > 0.1  # it really swung
    assert r.metrics()["joint_limit_violation_rad"] > 0.1  # through its limits


def test_hard_stops_only_take_energy_away(hold) -> None:
    # The same free arm with its stops (the default): it hits q2 = ±π and loses energy there,
    # never gains any, and stays within the limits.
    setup = hold(1.0, controller=lambda m: _Constant(m, [0.0, 0.0]))
    r = simulate(setup)
    e = np.array([_energy(setup.robot, q, dq) for q, dq in zip(r.q, r.dq)])
    assert np.all(np.diff(e) < 1e-6 * abs(e[0]))
    assert e[-1] < e[0] - 0.5  # an inelastic stop took a good part of it
    assert np.all(np.abs(r.q[:, 1]) <= np.pi)
    assert 0 < r.metrics()["joint_limit_violation_rad"] < 0.05  # one step's penetration


def test_torque_is_held_and_saturated(hold) -> None:
    setup = hold(0.2, controller=lambda m: _Constant(m, [100.0, -100.0]))
    r = simulate(setup)
    np.testing.assert_allclose(r.tau, np.tile([40.0, -40.0], (len(r.t), 1)))
    np.testing.assert_allclose(r.tau_cmd[:, 0], 100.0)
    m = r.metrics()
    assert m["max_abs_torque_nm"] == 40.0 and m["max_abs_commanded_torque_nm"] == 100.0


def test_non_finite_torque_stops_the_run_and_keeps_the_result(hold) -> None:
    setup = hold(1.0, controller=lambda m: _Constant(m, [0.0, 0.0], nan_after=0.25))
    r = simulate(setup)
    assert r.diverged and r.diverged_at == pytest.approx(0.25)
    assert len(r.t) == 251 and np.all(np.isfinite(r.q))
    assert r.metrics()["diverged"] is True


def test_channels_are_recorded_as_declared_and_only_those(hold) -> None:
    r = simulate(hold(0.1, controller=lambda m: _Constant(m, [1.0, -2.0])))
    assert set(r.channels) == {"count", "twice"}
    np.testing.assert_array_equal(r.channels["count"], np.arange(len(r.t)))  # state advanced
    np.testing.assert_array_equal(r.channels["twice"], np.tile([2.0, -4.0], (len(r.t), 1)))
    assert r.channel_info["twice"].labels == ("a", "b") and r.channel("none") is None


class _WithAnEmptyChannel(_Constant):
    """A channel of no values between two others (AFRBC's k_x on an arm without task regions)."""

    @property
    def channels(self):
        return {"count": Channel((), "-", "samples seen before this one"),
                "none": Channel((0,), "-", "one value per task region: none here"),
                "twice": Channel((2,), "N·m", "twice the torque", ("a", "b"))}

    def compute(self, t, q, dq, state, ref=None) -> Output:
        out = super().compute(t, q, dq, state, ref)
        return out._replace(log={**out.log, "none": np.zeros(0)})


def test_a_channel_of_no_values_runs_in_the_loop_and_in_step(hold) -> None:
    # The trampoline takes dimensions from 1: the twin of AFRBC on a UR5 could not run at all.
    setup = hold(0.1, controller=lambda m: _WithAnEmptyChannel(m, [1.0, -2.0]))
    r = simulate(setup)
    assert set(r.channels) == {"count", "none", "twice"} and r.channels["none"].shape == (
        len(r.t), 0)
    np.testing.assert_array_equal(r.channels["count"], np.arange(len(r.t)))
    np.testing.assert_array_equal(r.channels["twice"], np.tile([2.0, -4.0], (len(r.t), 1)))
    ctrl = setup.controller
    ctrl.set_trajectory(setup.trajectory)
    tau = ctrl.step(0.0, setup.q0, np.zeros(2))
    np.testing.assert_array_equal(tau, [1.0, -2.0])


def test_the_trampolines_adapter_holds_its_controller_and_advances_a_computed_sample(
        hold) -> None:
    import gc

    from elregion.controllers.adapter import LoopAdapter

    setup = hold(0.1)
    ctrl = _Constant(setup.model, [1.0, -2.0])
    strong, weak = LoopAdapter(ctrl), LoopAdapter(ctrl, weak=True)
    assert strong.controller is ctrl and weak.controller is ctrl
    weak.reset()
    with pytest.raises(RuntimeError, match="advance before compute"):
        weak.advance(1e-3)
    del ctrl
    gc.collect()
    assert strong.controller.value.tolist() == [1.0, -2.0]  # the strong one keeps it
    del strong
    gc.collect()
    with pytest.raises(ReferenceError, match="is gone"):
        weak.controller  # noqa: B018


def test_result_shapes_and_names(build) -> None:
    r = simulate(build(scenario(duration=0.5), "default"))
    k = len(r.t)
    assert k == 501 and r.q.shape == (k, 2) and r.x.shape == (k, 2) and r.p.shape == (k, 3)
    assert r.rho.shape == (k, 2) and r.channels["coefficients"].shape == (k, 2)
    assert r.region_kinds == ("external", "internal")
    assert r.region_names == ("q2 = 0", "q2 = π")
    assert r.joint_names == ("q1", "q2") and r.task_axes == ("x", "z")
    assert r.preset == "default" and r.controller == "afrbc"
    np.testing.assert_allclose(r.q[0], [-0.5, 0.05])
    np.testing.assert_allclose(r.region_radii, [np.pi / 12] * 2)
    assert np.all(np.isfinite(r.region_bands)) and np.all(r.push_bands[0] <= r.region_bands[0])


def test_same_seed_same_metrics_other_seed_differs(build) -> None:
    s = scenario(duration=0.5)
    a = simulate(build(s)).metrics()
    b = simulate(build(s)).metrics()
    c = simulate(build(dataclasses.replace(s, seed=1))).metrics()
    assert a == b
    assert a["task_max_error_m"] != c["task_max_error_m"]


def test_noise_off_makes_seeds_irrelevant(build) -> None:
    s = scenario(preset="ideal", duration=0.3)
    assert simulate(build(s)).metrics() == simulate(build(dataclasses.replace(s, seed=7))).metrics()


def test_external_torque_window_and_friction_act_on_the_plant(hold) -> None:
    kick = PlantParams(tau_ext=(5.0, 0.0), tau_ext_window=(0.1, 0.2))
    free = hold(0.4, controller=lambda m: _Constant(m, [0.0, 0.0]))
    kicked = hold(0.4, controller=lambda m: _Constant(m, [0.0, 0.0]), plant=kick)
    a, b = simulate(free), simulate(kicked)
    np.testing.assert_allclose(a.q[:100], b.q[:100])
    assert np.max(np.abs(a.q[-1] - b.q[-1])) > 1e-3
    damped = hold(0.4, controller=lambda m: _Constant(m, [0.0, 0.0]),
                    plant=PlantParams(viscous=2.0))
    c = simulate(damped)
    assert np.max(np.abs(c.dq[-1])) < np.max(np.abs(a.dq[-1]))


def test_armature_is_the_plants_alone(build) -> None:
    # Rotor inertia slows the plant's response to the same torque; the controller's model
    # does not know it.
    setup = build(Scenario(robot="exo2dof", duration=0.3, q0=(0.3, 0.8),
                           trajectory=TrajectoryParams(kind="hold"),
                           plant=PlantParams(armature=0.05)))
    assert np.all(setup.robot.model.armature == 0.05)
    assert not np.any(setup.model.model.armature)
    q, v, tau = np.array([0.3, 0.8]), np.zeros(2), np.array([2.0, 1.0])
    slow = setup.robot.forward_dynamics(q, v, tau)
    fast = setup.model.with_mass_scale(1 / 1.0).forward_dynamics(q, v, tau)
    assert np.all(np.abs(slow) < np.abs(fast))


def test_measurement_delay_shows_the_controller_the_past(hold) -> None:
    class Echo(_Constant):
        @property
        def channels(self):
            return {"q_seen": Channel((2,), "rad", "the q the controller received")}

        def compute(self, t, q, dq, state, ref=None):
            out = super().compute(t, q, dq, state, ref)
            return out._replace(log={"q_seen": q})

    setup = hold(0.2, controller=lambda m: Echo(m, [3.0, 0.0]), plant=PlantParams(delay=3))
    r = simulate(setup)
    seen = r.channels["q_seen"]
    np.testing.assert_array_equal(seen[:4], np.tile(r.q[0], (4, 1)))  # the start, then...
    np.testing.assert_array_equal(seen[3:], r.q[:-3])  # ...the state of three periods ago


def test_a_setup_whose_plant_section_was_replaced_gets_its_own_plant(hold) -> None:
    # simulate steps setup.plant only while it was built from the setup's own pieces.
    setup = hold(0.3, controller=lambda m: _Constant(m, [0.0, 0.0]))
    damped = dataclasses.replace(setup, scenario=dataclasses.replace(
        setup.scenario, plant=PlantParams(viscous=2.0)))
    assert damped.plant is setup.plant  # built for the free arm
    a, b = simulate(setup), simulate(damped)
    fresh = simulate(hold(0.3, controller=lambda m: _Constant(m, [0.0, 0.0]),
                          plant=PlantParams(viscous=2.0)))
    np.testing.assert_array_equal(b.q, fresh.q)
    assert np.max(np.abs(a.dq[-1])) > np.max(np.abs(b.dq[-1]))
    again = simulate(setup)  # the same plant, run twice: the same run
    np.testing.assert_array_equal(again.q, a.q)
