"""AFRBC: the paper's claims as properties, the readings of (33), and the reference case."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from elregion.config import (
    AFRBCParams,
    RegionParams,
    Scenario,
    TaskSpaceParams,
    TrajectoryParams,
    load_scenario,
)
from elregion.fuzzy import table_i_system
from elregion.sim import _rk4, build, simulate
from elregion.trajectories import sample_reference


def _lyapunov_run(feedforward: str, flip_adaptation: bool = False, gamma: float | None = 5.0,
                  duration: float = 2.0, alpha1: str = "projected", q2_start: float | None = None,
                  regions: RegionParams | None = None, pull_max: float = 3.0) -> np.ndarray:
    """V along a run on an exact model, fixed coefficients, Λ = 0.

    V = P_s + P_x + ½ z2ᵀ M z2 (+ ½ Σ Θ̃ᵀΓ⁻¹Θ̃ with Θ* = 0: the nominal model is exact, so the
    fuzzy residual's ideal weights are zero and Θ̃ = Θ̂, started at random). By default the arm
    starts next to the trajectory, far from the regions; ``q2_start`` starts it elsewhere (inside
    a region) and then the torque is applied unsaturated, as the continuous-time law assumes.
    """
    sc = Scenario(
        robot="exo2dof", duration=duration,
        trajectory=TrajectoryParams(center=(0.0, 1.2), amplitude=(0.3, 0.3), frequency=0.1),
        regions=regions or RegionParams(tuning="off"),
        task_space=TaskSpaceParams(tune_kp=False, tune_kx=False, k_p=5.0, alpha_x=20.0,
                                   pull_max=pull_max),
        afrbc=AFRBCParams(K2=(20.0, 10.0), Lambda=0.0, gamma=gamma, feedforward=feedforward,
                          alpha_dot="filtered", alpha_dot_filter=0.0, alpha1=alpha1,
                          theta_max=1e9),
    )
    setup = build(sc)
    robot, ctrl = setup.robot, setup.controller
    if ctrl.theta is not None:
        ctrl.theta = np.random.default_rng(0).normal(scale=0.5, size=ctrl.theta.shape)
    dt = sc.dt
    t = np.arange(int(round(duration / dt)) + 1) * dt
    ref = sample_reference(robot, setup.trajectory, t)
    q, v = ref.q_d[0] + np.array([0.03, -0.03]), np.zeros(2)
    if q2_start is not None:
        q[1] = q2_start
    values = []
    for k in range(len(t)):
        out = ctrl.compute(t[k], q, v, ref.at(k))
        if q2_start is None:
            assert np.all(np.abs(out.tau_raw) < robot.effort)  # no saturation: V̇ ≤ 0 applies
        z2 = out.log["z2"]
        V = out.log["potential"] + 0.5 * z2 @ robot.mass_matrix(q) @ z2
        if ctrl.theta is not None:
            V += 0.5 * np.sum(ctrl.theta**2 / ctrl.gamma)  # Σ_j Θ̃_jᵀΘ̃_j / Γ_j
        values.append(V)
        if k == len(t) - 1:
            break
        tau = out.tau if q2_start is None else out.tau_raw
        q, v = _rk4(lambda a, b, c: robot.forward_dynamics(a, b, c), q, v, tau, dt)
        rate = out.theta_rate
        ctrl.integrate(-rate if (flip_adaptation and rate is not None) else rate, dt)
    return np.array(values)


@pytest.mark.parametrize("alpha1", ["projected", "resolved"])
def test_v_dot_is_nonpositive_along_a_run(alpha1) -> None:
    V = _lyapunov_run("nominal", alpha1=alpha1)
    dV = np.diff(V) / 1e-3
    assert V[-1] < 1e-6 * V[0]
    assert dV.max() < 1e-6  # numerical noise only; typical |V̇| at the start is ~7
    assert dV.min() < -1.0


@pytest.mark.parametrize("beta", [1e-3, 1e-2])
def test_v_dot_is_nonpositive_leaving_a_region(beta) -> None:
    # Start inside the external region (q2 = 0.12 < b): the push is active and V = P_s + P_x +
    # ½z2ᵀMz2 must still fall. The law of the proof: push and pull uncapped (a cap makes them
    # no longer the gradients of P_s, P_x), fixed β, unsaturated torque. A larger β at this
    # start makes P_s too stiff for 1 kHz sampling (the discrete loop, not the law, fails).
    regions = RegionParams(tuning="off", beta=beta, eta=beta, push_max=float("inf"))
    V = _lyapunov_run("nominal", alpha1="resolved", duration=1.0, q2_start=0.12,
                      regions=regions, pull_max=float("inf"))
    dV = np.diff(V) / 1e-3
    assert dV.max() < 0  # strictly decreasing all along, while inside and after leaving
    assert V[-1] < 1e-4 * V[0]


def test_v_rises_when_the_pull_is_capped() -> None:
    # The same start with the default pull cap: Δε_x is then not ∂P_x/∂x and V can grow —
    # the cap is a deliberate deviation from the proof (DESIGN; README "deviations").
    regions = RegionParams(tuning="off", beta=1e-3, eta=1e-3, push_max=float("inf"))
    V = _lyapunov_run("nominal", alpha1="resolved", duration=1.0, q2_start=0.12,
                      regions=regions, pull_max=3.0)
    assert np.diff(V).max() > 0


@pytest.mark.parametrize("gamma", [5.0, None])
def test_v_dot_with_adaptation_and_the_sign_of_eq43(gamma) -> None:
    # gamma None: the per-joint Γ_j = gamma_inertia · M̂_jj(q_home), V weighted by each 1/Γ_j.
    V = _lyapunov_run("nominal_fuzzy", gamma=gamma)
    assert np.diff(V).max() < 0  # strictly decreasing with Θ̃ ≠ 0
    # With the opposite sign of the update law (the sign error of (47)), V grows somewhere.
    V_wrong = _lyapunov_run("nominal_fuzzy", gamma=gamma, flip_adaptation=True)
    assert np.diff(V_wrong).max() > 0


@pytest.mark.parametrize("reading", ["min_norm", "projected", "resolved", "simple"])
def test_alpha1_readings_meet_the_lyapunov_constraint(reading) -> None:
    s, _ = load_scenario(None)
    s = dataclasses.replace(s, duration=0.05, afrbc=dataclasses.replace(s.afrbc, alpha1=reading))
    setup = build(s)
    ref = sample_reference(setup.robot, setup.trajectory, np.array([0.0])).at(0)
    q = np.array([-0.4, 0.6])
    dq = np.array([0.2, -0.1])
    log = setup.controller.compute(0.0, q, dq, ref).log
    A1, alpha1, s_val = log["A1"], log["alpha1"], log["s"]
    v = alpha1 + A1
    a2, eps = float(A1 @ A1), s.afrbc.alpha1_eps
    if reading == "min_norm":
        assert A1 @ v == pytest.approx(s_val * a2 / (a2 + eps), rel=1e-9)
        np.testing.assert_allclose(np.cross(np.append(v, 0), np.append(A1, 0)), 0, atol=1e-12)
    elif reading in ("projected", "resolved"):
        v0 = ref.dq_d if reading == "projected" else setup.controller._resolved_rate(
            setup.model.jacobian(q), ref)
        correction = (s_val - A1 @ v0) * a2 / (a2 + eps)
        assert A1 @ v == pytest.approx(A1 @ v0 + correction, rel=1e-9)
        # away from singularities the resolved rate is J⁻¹ẋ_d
        if reading == "resolved":
            np.testing.assert_allclose(setup.model.jacobian(q) @ v0, ref.dx_d, atol=1e-12)
    else:
        np.testing.assert_allclose(v, ref.dq_d, atol=1e-15)


def test_adaptation_rate_is_eq43_and_theta_stays_in_its_box() -> None:
    s, _ = load_scenario(None)
    s = dataclasses.replace(s, duration=2.0, afrbc=dataclasses.replace(
        s.afrbc, gamma=(1e4, 2e3), theta_max=2.0))
    setup = build(s)
    ctrl = setup.controller
    ref = sample_reference(setup.robot, setup.trajectory, np.array([0.0])).at(0)
    q, dq = np.array([-0.5, 0.4]), np.array([0.1, 0.2])
    out = ctrl.compute(0.0, q, dq, ref)
    xi = ctrl._basis(q, dq)
    np.testing.assert_allclose(out.theta_rate,
                               -np.array([1e4, 2e3]) * xi * out.log["z2"][None, :])
    np.testing.assert_allclose(xi.sum(axis=0), 1.0)
    r = simulate(setup)
    assert np.all(np.abs(ctrl.theta) <= 2.0)
    assert np.nanmax(r.theta_norm) <= 2.0 * np.sqrt(ctrl.theta.size)


def test_tables_tuning_reads_table_i() -> None:
    s, _ = load_scenario(None, "paper")
    setup = build(dataclasses.replace(s, duration=0.05))
    ref = sample_reference(setup.robot, setup.trajectory, np.array([0.0])).at(0)
    q, dq = np.array([-0.5, 0.1]), np.array([0.0, -0.4])
    log = setup.controller.compute(0.0, q, dq, ref).log
    assert log["coefficients"][0] == pytest.approx(float(table_i_system(0.1, -0.4)))


def test_step_api_matches_the_simulator() -> None:
    s, _ = load_scenario(None, "ideal")
    s = dataclasses.replace(s, duration=0.2)
    setup = build(s)
    r = simulate(setup)
    online = build(s).controller
    online.set_trajectory(setup.trajectory)
    for k in (0, 1, 2):  # the adaptive state is carried from call to call
        tau = online.step(float(r.t[k]), r.q[k], r.dq[k])
        np.testing.assert_allclose(tau, r.tau[k], rtol=1e-9, atol=1e-9)


def test_step_without_trajectory_is_refused() -> None:
    from elregion.exceptions import InvalidParameter

    s, _ = load_scenario(None)
    ctrl = build(dataclasses.replace(s, duration=0.1)).controller
    with pytest.raises(InvalidParameter, match="set_trajectory"):
        ctrl.step(0.0, np.zeros(2), np.zeros(2))


# ----------------------------------------------------------------------------- the reference case
@pytest.fixture(scope="module")
def reference_runs():
    s, _ = load_scenario(None)  # default preset: 20 % mass error, friction and noise
    s = dataclasses.replace(s, duration=20.0)  # the 20 s reference run of DESIGN.md §6
    return {c: simulate(build(dataclasses.replace(s, controller=c))).metrics()
            for c in ("afrbc", "dls", "pinv")}


def test_reference_case_afrbc(reference_runs) -> None:
    m = reference_runs["afrbc"]
    assert not m["diverged"]
    assert m["exit_singular_region_s"] is not None and m["exit_singular_region_s"] <= 0.1
    assert m["task_rmse_m"] <= 5e-3
    assert m["max_abs_torque_nm"] <= 40.0


def test_reference_case_afrbc_beats_inverse_jacobian_controllers(reference_runs) -> None:
    afrbc = reference_runs["afrbc"]["task_rmse_m"]
    assert afrbc < reference_runs["dls"]["task_rmse_m"]
    assert afrbc < reference_runs["pinv"]["task_rmse_m"]
    # the plain inverse drives through the singularity: it asks for far more than the motors have
    assert reference_runs["pinv"]["max_abs_commanded_torque_nm"] > 100.0
    assert reference_runs["pinv"]["min_singularity_measure"] < 1e-3


def test_paper_preset_runs_to_the_end_and_fails_visibly() -> None:
    s, _ = load_scenario(None, "paper")
    r = simulate(build(dataclasses.replace(s, duration=5.0), "paper"))
    m = r.metrics()
    assert len(r.t) == 5001 and not m["diverged"]
    assert m["max_abs_commanded_torque_nm"] > 1e4  # the raw barrier gradient (DESIGN §2)
    assert m["task_rmse_m"] > 0.05  # thrown out of the tracking region


@pytest.mark.parametrize("side_band, flips", [(0.1, False), (0.0, True)])
def test_push_keeps_its_side_where_noise_decides_it(side_band, flips) -> None:
    # On the exoskeleton's external set q2 = 0 the side is sign(q2): a measurement 1e-6 rad to
    # either side of the set. Within ρ < side_band the push keeps the side it had.
    sc = Scenario(robot="exo2dof", regions=RegionParams(tuning="off", side_band=side_band))
    ctrl = build(sc).controller
    dq = np.zeros(2)
    first = ctrl._joint_push(np.array([0.3, 1e-6]), dq)[0][1]
    second = ctrl._joint_push(np.array([0.3, -1e-6]), dq)[0][1]
    assert abs(first) > 0
    assert second == pytest.approx(-first if flips else first, rel=1e-6)
    # Farther out than side_band the side is read again from the measurement.
    third = ctrl._joint_push(np.array([0.3, -0.5 * sc.regions.b_external]), dq)[0][1]
    assert np.sign(third) == -np.sign(first)


def test_push_side_is_forgotten_outside_the_region_and_on_reset() -> None:
    sc = Scenario(robot="exo2dof", regions=RegionParams(tuning="off"))
    ctrl = build(sc).controller
    dq = np.zeros(2)
    first = ctrl._joint_push(np.array([0.3, 1e-6]), dq)[0][1]
    ctrl._joint_push(np.array([0.3, 2.0 * sc.regions.b_external]), dq)  # out of the region
    assert ctrl._joint_push(np.array([0.3, -1e-6]), dq)[0][1] == pytest.approx(-first)
    ctrl.reset()
    assert not ctrl._side
    assert ctrl._joint_push(np.array([0.3, 1e-6]), dq)[0][1] == pytest.approx(first)


def test_measure_region_push_keeps_its_side_on_the_stretched_panda() -> None:
    # The Panda's stretched set is a coupled one (σ_min has a kink there): two samples 1e-5 rad
    # apart across it give opposite gradients, the push keeps the first one's direction.
    sc, _ = load_scenario("configs/panda.yaml", "edge")
    ctrl = build(sc).controller
    region = ctrl.regions[0]
    q = region.sets[0].q
    offset = np.zeros(7)
    offset[3] = 1e-3
    normal = region.distance(q + offset)[1]
    step = 1e-5 * normal / np.linalg.norm(normal)
    g_plus, g_minus = region.distance(q + step)[1], region.distance(q - step)[1]
    assert g_plus @ g_minus < 0
    push_plus = ctrl._joint_push(q + step, np.zeros(7))[0]
    kept = ctrl._side[0]
    push_minus = ctrl._joint_push(q - step, np.zeros(7))[0]
    assert ctrl._side[0] @ kept > 0
    assert np.linalg.norm(push_plus) > 0.1 and push_minus @ push_plus > 0.99 * push_plus @ push_plus
