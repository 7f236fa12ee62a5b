"""AFRBC: the paper's claims as properties, the readings of (33), and the reference case."""

from __future__ import annotations

import dataclasses
import types

import numpy as np
import pytest

from elregion import core
from elregion.fuzzy import table_i_system
from elregion.scenario.config import (
    AFRBCParams,
    RegionParams,
    Scenario,
    TaskSpaceParams,
    TrajectoryParams,
)
from elregion.simulation.loop import _rk4, simulate
from elregion.trajectories import sample_reference
from tests.conftest import scenario


def _lyapunov_run(build, feedforward: str, flip_adaptation: bool = False,
                  gamma: float | None = 5.0, duration: float = 2.0, alpha1: str = "projected",
                  q2_start: float | None = None, regions: RegionParams | None = None,
                  pull_max: float = 3.0) -> np.ndarray:
    """V along a run on an exact model, fixed coefficients, Λ = 0.

    V = P_s + P_x + ½ z2ᵀ M z2 (+ ½ Σ Θ̃ᵀΓ⁻¹Θ̃ with Θ* = 0: the nominal model is exact, so the
    fuzzy residual's ideal weights are zero and Θ̃ = Θ̂, started at random). By default the arm
    starts next to the trajectory, far from the regions; ``q2_start`` starts it elsewhere (inside
    a region) and then the torque is applied unsaturated, as the continuous-time law assumes.
    """
    # The law of the proof: exact measurements (no filter), no velocity-level error loop, no
    # torque budget or guard, the pull not yielding, no cap on the push's or the pull's
    # stiffness (a factor on ∂P/∂q that depends on q is not the gradient of P) — the deviations
    # are tested elsewhere.
    sc = Scenario(
        robot="exo2dof", duration=duration,
        trajectory=TrajectoryParams(center=(0.0, 1.2), amplitude=(0.3, 0.3), frequency=0.1),
        regions=dataclasses.replace(regions or RegionParams(tuning="off"), pull_yields=False,
                                    push_stiffness=float("inf")),
        task_space=TaskSpaceParams(tune_kp=False, tune_kx=False, k_p=5.0, alpha_x=20.0,
                                   pull_max=pull_max, pull_stiffness=float("inf")),
        sections={"afrbc": AFRBCParams(K2=(20.0, 10.0), Lambda=0.0, gamma=gamma,
                                       feedforward=feedforward, alpha_dot="filtered",
                                       alpha_dot_filter=0.0, alpha1=alpha1, theta_max=1e9,
                                       velocity_filter=0.0, position_bandwidth=float("inf"),
                                       error_rate=0.0, torque_budget=False,
                                       torque_guard=False)},
    )
    setup = build(sc)
    robot, ctrl = setup.robot, setup.controller
    state = ctrl.initial_state()
    if state.theta.size:
        state = state.replace(theta=np.random.default_rng(0).normal(
            scale=0.5, size=state.theta.shape))
    dt = sc.dt
    t = np.arange(int(round(duration / dt)) + 1) * dt
    ref = sample_reference(robot, setup.trajectory, t)
    q, v = ref.q_d[0] + np.array([0.03, -0.03]), np.zeros(2)
    if q2_start is not None:
        q[1] = q2_start
    values = []
    for k in range(len(t)):
        out = ctrl.compute(t[k], q, v, state, ref.at(k))
        if q2_start is None:
            assert np.all(np.abs(out.tau_raw) < robot.effort)  # no saturation: V̇ ≤ 0 applies
        z2 = out.log["z2"]
        V = out.log["potential"] + 0.5 * z2 @ robot.mass_matrix(q) @ z2
        if state.theta.size:
            V += 0.5 * np.sum(state.theta**2 / ctrl.gains["gamma"])  # Σ_j Θ̃_jᵀΘ̃_j / Γ_j
        values.append(V)
        if k == len(t) - 1:
            break
        tau = out.tau if q2_start is None else out.tau_raw
        q, v = _rk4(lambda a, b, c: robot.forward_dynamics(a, b, c), q, v, tau, dt)
        if flip_adaptation and out.update.theta_rate is not None:
            out = out._replace(update=out.update.replace(-out.update.theta_rate))
        state = ctrl.advance(state, out, dt)
    return np.array(values)


@pytest.mark.parametrize("alpha1", ["projected", "resolved"])
def test_v_dot_is_nonpositive_along_a_run(build, alpha1) -> None:
    V = _lyapunov_run(build, "nominal", alpha1=alpha1)
    dV = np.diff(V) / 1e-3
    assert V[-1] < 1e-6 * V[0]
    assert dV.max() < 1e-6  # numerical noise only; typical |V̇| at the start is ~7
    assert dV.min() < -1.0


@pytest.mark.parametrize("beta", [1e-3, 1e-2])
def test_v_dot_is_nonpositive_leaving_a_region(build, beta) -> None:
    # Start inside the external region (q2 = 0.12 < b): the push is active and V = P_s + P_x +
    # ½z2ᵀMz2 must still fall. The law of the proof: push and pull uncapped (a cap makes them
    # no longer the gradients of P_s, P_x), fixed β, unsaturated torque. A larger β at this
    # start makes P_s too stiff for 1 kHz sampling (the discrete loop, not the law, fails).
    regions = RegionParams(tuning="off", beta=beta, eta=beta, push_max=float("inf"))
    V = _lyapunov_run(build, "nominal", alpha1="resolved", duration=1.0, q2_start=0.12,
                      regions=regions, pull_max=float("inf"))
    dV = np.diff(V) / 1e-3
    assert dV.max() < 0  # strictly decreasing all along, while inside and after leaving
    assert V[-1] < 1e-4 * V[0]


def test_v_rises_when_the_pull_is_capped(build) -> None:
    # The same start with the default pull cap: Δε_x is then not ∂P_x/∂x and V can grow —
    # the cap is a deliberate deviation from the proof (docs/concepts/law.md, the departures).
    regions = RegionParams(tuning="off", beta=1e-3, eta=1e-3, push_max=float("inf"))
    V = _lyapunov_run(build, "nominal", alpha1="resolved", duration=1.0, q2_start=0.12,
                      regions=regions, pull_max=3.0)
    assert np.diff(V).max() > 0


@pytest.mark.parametrize("gamma", [5.0, None])
def test_v_dot_with_adaptation_and_the_sign_of_eq43(build, gamma) -> None:
    # gamma None: the per-joint Γ_j = gamma_inertia · M̂_jj(q_home), V weighted by each 1/Γ_j.
    V = _lyapunov_run(build, "nominal_fuzzy", gamma=gamma)
    assert np.diff(V).max() < 0  # strictly decreasing with Θ̃ ≠ 0
    # With the opposite sign of the update law (the sign error of (47)), V grows somewhere.
    V_wrong = _lyapunov_run(build, "nominal_fuzzy", gamma=gamma, flip_adaptation=True)
    assert np.diff(V_wrong).max() > 0


def _pushes(ctrl):
    """Δε_q of the controller's law (the core's), as ``pushes(q, q̇, h, filtered, side)``."""
    def call(q, dq, h, filtered, side):
        return types.SimpleNamespace(**ctrl.law.pushes(q, dq, h, filtered, side, q))
    return call


def _controller(build, **overrides):
    setup = build(scenario(**{"duration": 0.05, **overrides}))
    ref = sample_reference(setup.robot, setup.trajectory, np.array([0.0])).at(0)
    return setup, ref


@pytest.mark.parametrize("reading", ["min_norm", "projected", "resolved", "simple"])
def test_alpha1_readings_meet_the_lyapunov_constraint(build, reading) -> None:
    setup, ref = _controller(build, afrbc__alpha1=reading)
    ctrl = setup.controller
    q = np.array([-0.4, 0.6])
    dq = np.array([0.2, -0.1])
    log = ctrl.compute(0.0, q, dq, ctrl.initial_state(), ref).log
    A1, alpha1, s_val = log["A1"], log["alpha1"], log["s"]
    v = alpha1 + A1
    a2, eps = float(A1 @ A1), ctrl.p.alpha1_eps
    law = core.load_core().law
    if reading == "min_norm":
        assert A1 @ v == pytest.approx(s_val * a2 / (a2 + eps), rel=1e-9)
        np.testing.assert_allclose(np.cross(np.append(v, 0), np.append(A1, 0)), 0, atol=1e-12)
    elif reading in ("projected", "resolved"):
        state = ctrl.initial_state()
        terms = setup.model.update(q, dq, dynamics=False, jacobian_dot=False)
        dx = setup.model.task_error(terms.p, terms.R, ref.p_d, ref.R_d)
        pushes = _pushes(ctrl)(q, dq, 0.0, state.coefficients, state.side)
        p = ctrl.p
        v0 = ref.dq_d if reading == "projected" else law.resolved_rate(
            terms.J, ref.dx_d, ref.dq_d, dx, pushes.rho, pushes.side, pushes.weight,
            p.ff_sigma_threshold, p.ff_lambda_max, p.error_rate, False, ctrl.rp.push_margin,
            ctrl.gains["push_band"])
        correction = (s_val - A1 @ v0) * a2 / (a2 + eps)
        assert A1 @ v == pytest.approx(A1 @ v0 + correction, rel=1e-9)
        # away from singularities (and regions) the resolved rate is J⁻¹(ẋ_d − λ_e Δx)
        if reading == "resolved":
            assert not np.any(pushes.rho < 1.0)
            np.testing.assert_allclose(terms.J @ v0, ref.dx_d - ctrl.p.error_rate * dx,
                                       atol=1e-12)
    else:
        np.testing.assert_allclose(v, ref.dq_d, atol=1e-15)


def test_adaptation_rate_is_eq43_and_theta_stays_in_its_box(build) -> None:
    setup, ref = _controller(build, afrbc__gamma=[1e4, 2e3], afrbc__theta_max=2.0,
                             duration=2.0)
    ctrl = setup.controller
    q, dq = np.array([-0.5, 0.4]), np.array([0.1, 0.2])
    out = ctrl.compute(0.0, q, dq, ctrl.initial_state(), ref)
    xi = ctrl.law.basis(q, dq)
    np.testing.assert_allclose(out.update.theta_rate,
                               -np.array([1e4, 2e3]) * xi * out.log["z2"][None, :])
    np.testing.assert_allclose(xi.sum(axis=0), 1.0)
    r = simulate(setup)
    assert np.nanmax(r.channels["theta_norm"]) <= 2.0 * np.sqrt(xi.size)
    # The projection: at the bound no entry's rate points outward, and a step stays inside.
    theta = np.full(xi.shape, 2.0)
    state = ctrl.initial_state().replace(theta=theta)
    out = ctrl.compute(0.0, q, np.array([-5.0, -5.0]), state, ref)
    assert np.all(out.update.theta_rate * theta <= 0)
    assert np.all(np.abs(ctrl.advance(state, out, 1.0).theta) <= 2.0)


def test_the_leakage_adds_minus_sigma_gamma_theta_to_eq43(build) -> None:
    """σ-modification: dΘ̂/dt = −Γ(ξ z2 + σ Θ̂); with z2 = 0 alone Θ̂ decays at rate σΓ."""
    setup, ref = _controller(build, afrbc__gamma=[1e2, 50.0], afrbc__leakage=0.01,
                             afrbc__theta_max=float("inf"))
    ctrl = setup.controller
    q, dq = np.array([-0.5, 0.4]), np.array([0.1, 0.2])
    theta = np.linspace(-1.0, 1.0, ctrl.law.rows * 2).reshape(-1, 2)
    state = ctrl.initial_state().replace(theta=theta)
    out = ctrl.compute(0.0, q, dq, state, ref)
    xi, z2 = ctrl.law.basis(q, dq), out.log["z2"]
    gamma = np.array([1e2, 50.0])
    np.testing.assert_allclose(out.update.theta_rate,
                               -gamma * xi * z2[None, :] - 0.01 * gamma * theta, rtol=1e-12)
    np.testing.assert_allclose(ctrl.law.adaptation_rate(theta, xi, np.zeros(2)),
                               -0.01 * gamma * theta, rtol=1e-15)


def test_tables_tuning_reads_table_i(build) -> None:
    setup = build(scenario(preset="paper", duration=0.05))
    ref = sample_reference(setup.robot, setup.trajectory, np.array([0.0])).at(0)
    q, dq = np.array([-0.5, 0.1]), np.array([0.0, -0.4])
    ctrl = setup.controller
    log = ctrl.compute(0.0, q, dq, ctrl.initial_state(), ref).log
    assert log["coefficients"][0] == pytest.approx(float(table_i_system(0.1, -0.4)))


def test_tuned_coefficients_are_low_passed_through_the_state(build) -> None:
    # The first sample takes the tuner's value; the next moves toward a new value by
    # h/(τ + h) of the way, τ = tuning_filter — the filter lives in the state, not the object.
    setup, ref = _controller(build, afrbc__tuning_filter=0.02, afrbc__velocity_filter=0.0,
                             afrbc__position_bandwidth=float("inf"))  # measurements as they are
    ctrl = setup.controller
    q, dq = np.array([-0.5, 0.1]), np.array([0.0, -0.4])
    s0 = ctrl.initial_state()
    out0 = ctrl.compute(0.0, q, dq, s0, ref)
    s1 = ctrl.advance(s0, out0, 1e-3)
    out1 = ctrl.compute(1e-3, q, -dq, s1, ref)
    raw = ctrl.compute(1e-3, q, -dq, s0, ref).log["coefficients"][0]  # no memory: the raw value
    first = out0.log["coefficients"][0]
    k = 1e-3 / (0.02 + 1e-3)
    assert out1.log["coefficients"][0] == pytest.approx(first + k * (raw - first), rel=1e-12)


def test_push_keeps_its_side_where_noise_decides_it(build) -> None:
    # On the exoskeleton's external set q2 = 0 the side is sign(q2): a measurement 1e-6 rad to
    # either side of the set. Within ρ < side_band the push keeps the side it had.
    for side_band, flips in ((0.1, False), (0.0, True)):
        sc = Scenario(robot="exo2dof", regions=RegionParams(tuning="off", side_band=side_band))
        ctrl = build(sc).controller
        pushes, r = _pushes(ctrl), len(ctrl.regions)
        dq, filt, none = np.zeros(2), np.full(r, np.nan), np.zeros((r, 2))
        first = pushes(np.array([0.3, 1e-6]), dq, 0.0, filt, none)
        second = pushes(np.array([0.3, -1e-6]), dq, 1e-3, filt, first.side)
        assert abs(first.push[1]) > 0
        assert second.push[1] == pytest.approx(-first.push[1] if flips else first.push[1],
                                               rel=1e-6)
        # Farther out than side_band the side is read again from the measurement.
        third = pushes(np.array([0.3, -0.5 * sc.regions.b_external]), dq, 1e-3, filt,
                       first.side)
        assert np.sign(third.push[1]) == -np.sign(first.push[1])
        # Outside the region the side is forgotten (its row is zero).
        out = pushes(np.array([0.3, 2.0 * sc.regions.b_external]), dq, 1e-3, filt, first.side)
        assert not out.side.any() and not out.push.any()


@pytest.mark.slow
def test_measure_region_push_keeps_its_side_on_the_stretched_panda(build) -> None:
    # The Panda's stretched set is a coupled one (σ_min has a kink there): two samples 1e-5 rad
    # apart across it give opposite gradients, the push keeps the first one's direction.
    ctrl = build(scenario("panda", "edge")).controller
    pushes, region, r = _pushes(ctrl), ctrl.regions[0], len(ctrl.regions)
    q = region.sets[0].q
    offset = np.zeros(7)
    offset[3] = 1e-3
    normal = region.distance(q + offset)[1]
    step = 1e-5 * normal / np.linalg.norm(normal)
    g_plus, g_minus = region.distance(q + step)[1], region.distance(q - step)[1]
    assert g_plus @ g_minus < 0
    filt, none = np.full(r, np.nan), np.zeros((r, 7))
    plus = pushes(q + step, np.zeros(7), 0.0, filt, none)
    minus = pushes(q - step, np.zeros(7), 1e-3, filt, plus.side)
    assert minus.side[0] @ plus.side[0] > 0
    assert np.linalg.norm(plus.push) > 0.1
    assert minus.push @ plus.push > 0.99 * plus.push @ plus.push


# ----------------------------------------------------------------------------- the reference case
@pytest.fixture(scope="module")
def reference_runs(build):
    sc = scenario(duration=20.0)  # default preset: 20 % mass error, friction and noise
    return {c: simulate(build(dataclasses.replace(sc, controller=c))).metrics()
            for c in ("afrbc", "dls", "pinv")}


@pytest.mark.slow
def test_reference_case_afrbc(reference_runs) -> None:
    m = reference_runs["afrbc"]
    assert not m["diverged"]
    assert m["exit_singular_region_s"] is not None and m["exit_singular_region_s"] <= 0.1
    assert m["task_rmse_m"] <= 5e-3
    assert m["max_abs_torque_nm"] <= 40.0


@pytest.mark.slow
def test_reference_case_afrbc_beats_inverse_jacobian_controllers(reference_runs) -> None:
    afrbc = reference_runs["afrbc"]["task_rmse_m"]
    assert afrbc < reference_runs["dls"]["task_rmse_m"]
    assert afrbc < reference_runs["pinv"]["task_rmse_m"]
    # the plain inverse drives through the singularity: it asks for far more than the motors have
    assert reference_runs["pinv"]["max_abs_commanded_torque_nm"] > 100.0
    assert reference_runs["pinv"]["min_singularity_measure"] < 1e-3


def test_paper_preset_fails_visibly(build) -> None:
    # The printed equations and gains: the raw barrier gradient and the arm thrown out of the
    # tracking region within the first second (the run goes on; it does not crash).
    r = simulate(build(scenario(preset="paper", duration=1.0)))
    m = r.metrics()
    assert len(r.t) == 1001 and not m["diverged"]
    assert m["max_abs_commanded_torque_nm"] > 1e4
    assert m["task_max_error_m"] > 0.05


# ------------------------------------------------- no chatter by design, delay (issue 26, 3–4)
def _run(build, sc):
    m = simulate(build(sc)).metrics()
    from elregion.simulation.metrics import run_status

    return m, run_status(m, pose=sc.task == "pose").status


@pytest.mark.slow
@pytest.mark.parametrize("mass_error", [-0.5, -0.375, -0.25, -0.125, 0.0, 0.125, 0.25, 0.375,
                                        0.5])
def test_no_limit_cycle_at_any_mass_error(build, mass_error) -> None:
    # With the fixed 0.05 rad/s layer a model 20 % light alternated every sample (872 N·m/s),
    # 50 % light 3137 N·m/s; the layer derived from the loop holds every model from −50 % to
    # +50 % (measured 4.1–8.4 N·m/s, 2.97–3.07 mm).
    m, status = _run(build, scenario(mass_error=mass_error))
    assert status == "ok"
    assert m["torque_rate_nm_s"] <= 10.0
    assert m["torque_alternation"] < 0.0  # smooth: no sign flip from one sample to the next
    assert m["task_rmse_m"] <= 3.2e-3
    assert m["max_torque_ratio"] <= 1.0


def _narrow_elbow(write_urdf) -> str:
    from tests.conftest import EXO_URDF

    text = EXO_URDF.read_text()
    start = text.index('<joint name="q2"')
    end = text.index("</joint>", start)
    joint = text[start:end].replace('lower="-3.141592653589793" upper="3.141592653589793"',
                                    'lower="0.9" upper="1.1"')
    return str(write_urdf(text[:start] + joint + text[end:]))


@pytest.mark.slow
@pytest.mark.parametrize("amplitude", [0.08, 0.09])
def test_a_narrow_elbow_with_its_reference_in_the_limit_bands(build, write_urdf,
                                                              amplitude) -> None:
    # The exoskeleton's elbow limited to [0.9, 1.1] rad, its reference swinging to within
    # 0.02 / 0.01 rad of both stops (inside both 0.05 rad bands): before the cap on the push's
    # stiffness, 457 / 623 N·m/s, bounces off the band's edge.
    sc = scenario("generic", urdf=_narrow_elbow(write_urdf), trajectory__center=[0.0, 1.0],
                  trajectory__amplitude=[0.3, amplitude])
    m, status = _run(build, sc)
    assert status == "ok"
    assert m["torque_rate_nm_s"] <= 30.0 and m["max_torque_ratio"] <= 1.0
    assert m["joint_limit_violation_rad"] == 0.0


@pytest.mark.slow
def test_the_ur5_carrying_an_unknown_3_kg_at_its_tool_on_mujoco(build) -> None:
    pytest.importorskip("mujoco")
    # Before: 220 N·m/s, the shoulder's command at its 150 N·m limit.
    m, status = _run(build, scenario("ur5", plant__engine="mujoco", plant__payload=3.0))
    assert status == "ok"
    assert m["torque_rate_nm_s"] <= 30.0 and m["max_torque_ratio"] < 1.0
    assert m["task_rmse_m"] <= 5e-3


@pytest.mark.slow
def test_tiago_on_the_generic_scenario(build) -> None:
    pytest.importorskip("example_robot_data")
    # Before: 265 N·m/s and 1.09× a limit in 3.7 % of the window (a 21 Hz wrist mode the pull,
    # 7 κ stiff in the joints, let the noise ring).
    m, status = _run(build, scenario("generic", robot="tiago", duration=20.0))
    assert status == "ok"
    assert m["torque_rate_nm_s"] <= 30.0 and m["max_torque_ratio"] <= 1.0


@pytest.mark.slow
@pytest.mark.parametrize("config", [None, "ur5", "panda"])
def test_three_samples_of_measurement_delay_told_to_the_filter(build, config) -> None:
    # Before, on the UR5: 727 N·m/s at 2 samples, 20 mm at 3 (the controller not told).
    told = scenario(config, plant__delay=3, afrbc__measurement_delay=3)
    m, status = _run(build, told)
    assert status == "ok"
    assert m["task_rmse_m"] <= 5e-3 and m["torque_rate_nm_s"] <= 30.0
    # The prediction brings back what the arm tracks without any delay, to 1 %.
    m0, _ = _run(build, scenario(config))
    assert m["task_rmse_m"] == pytest.approx(m0["task_rmse_m"], rel=0.01)
