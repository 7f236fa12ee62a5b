"""The compiled core's law piece by piece against its Python reference, at random inputs.

Each function the core composes AFRBC's compute from — the measurement filter, the fuzzy
inference and bases, the region pushes, the task pull and its gains, the resolved rate, the
torque budget and guard, the virtual control, the adaptation law — is bound in
``elregion._core.law`` (or on the law, ``ctrl.law``) and held here to the readable reference
(``tests/reference``, ``elregion.regions.potentials``, ``elregion.fuzzy``). A parameter exists on
both
sides or on neither: the dataclasses of ``elregion.scenario.params`` are the schema.
"""

from __future__ import annotations

import dataclasses
import math
import types

import numpy as np
import pytest

from elregion import core
from elregion.fuzzy import (
    FuzzyBasis,
    JointGaussianBasis,
    RegionTuner,
    kp_system,
    kx_system,
    table_i_system,
    table_ii_system,
)
from elregion.regions import TaskSpaceRegion
from elregion.regions.potentials import (
    internal_task_potential,
    region_push,
    task_pull,
    tracking_potential,
)
from elregion.scenario import params
from elregion.scenario.params import field_meta
from elregion.trajectories import sample_reference
from tests.conftest import scenario
from tests.reference import twin
from tests.reference.loop_rate import boundary_layer, pull_scale
from tests.reference.observer import MeasurementFilter, predict_present

law = core.load_core().law


def _close(a, b, rtol=1e-12, atol=1e-14) -> None:
    np.testing.assert_allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                               rtol=rtol, atol=atol)


# ---------------------------------------------------------------------------- the schema
@pytest.mark.parametrize("section, cls", [
    ("afrbc", params.AFRBCParams), ("regions", params.RegionParams),
    ("task_space", params.TaskSpaceParams), ("dls", params.DLSParams),
    ("transpose", params.TransposeParams), ("servo", params.ServoParams)])
def test_every_parameter_exists_on_both_sides(section, cls) -> None:
    python = [f.name for f in dataclasses.fields(cls)]
    assert law.parameter_fields()[section] == python


def test_every_named_choice_is_the_schemas() -> None:
    choices = law.parameter_choices()
    schema = {f.name: field_meta(f)["choices"]
              for cls in (params.AFRBCParams, params.RegionParams, params.TaskSpaceParams)
              for f in dataclasses.fields(cls) if field_meta(f)["choices"]}
    assert {k: tuple(v) for k, v in choices.items()} == schema


def test_a_parameter_the_core_does_not_know_is_refused(build) -> None:
    from elregion.controllers.afrbc import afrbc_setup

    setup = build(scenario(duration=0.01))
    c = setup.controller
    spec = afrbc_setup(c.model, c.regions, c.task_regions, c.rp, c.tp, c.p, c.torque_limit,
                       c.q_range)
    spec["afrbc"] = {**spec["afrbc"], "new_gain": 1.0}
    with pytest.raises(ValueError, match="no parameter 'new_gain'"):
        core.load_core().AFRBCLaw(core.arm_model(c.model), spec)
    del spec["afrbc"]["new_gain"], spec["afrbc"]["leakage"]
    with pytest.raises(ValueError, match="no 'leakage'"):
        core.load_core().AFRBCLaw(core.arm_model(c.model), spec)


# ---------------------------------------------------------------------------- pure pieces
def test_the_measurement_filter(rng) -> None:
    for tau_v, omega_q in ((0.005, 15.0), (0.0, 15.0), (0.01, math.inf)):
        ref = MeasurementFilter(tau_v, omega_q)
        for _ in range(50):
            n = int(rng.integers(1, 8))
            q_hat, v_hat, d_hat, a_hat, q, dq = (rng.normal(size=n) for _ in range(6))
            h = float(rng.choice([0.0, 1e-3, 2e-3]))
            if rng.random() < 0.1:
                q_hat = np.full(n, np.nan)
            want = ref(q_hat, v_hat, d_hat, a_hat, q, dq, h)
            got = law.measurement_filter(tau_v, omega_q, q_hat, v_hat, d_hat, a_hat, q, dq, h)
            for g, w in zip(got, want):
                _close(g, w)


def test_the_prediction_across_a_delay(rng) -> None:
    for _ in range(50):
        n, rows = int(rng.integers(1, 8)), int(rng.integers(1, 6))
        a_hat = rng.normal(size=(rows, n))
        d_hat, q, v = (rng.normal(size=n) for _ in range(3))
        h = float(rng.choice([0.0, 1e-3, 2e-3]))
        want = predict_present(a_hat, d_hat, h, q, v)
        got = law.predict_present(a_hat, d_hat, h, q, v)
        for g, w in zip(got, want):
            _close(g, w)
    # A constant acceleration is carried exactly: the trapezoid integrates a linear v exactly.
    h, d = 1e-3, 4
    a, d_hat, q, v = (rng.normal(size=3) for _ in range(4))
    q_now, v_now = law.predict_present(np.tile(a - d_hat, (d + 1, 1)), d_hat, h, q, v)
    _close(v_now, v + d * h * a)
    _close(q_now, q + d * h * v + 0.5 * (d * h) ** 2 * a)
    # Row 0 is the filter's own step, not the prediction's; one row predicts nothing.
    same = law.predict_present(rng.normal(size=(1, 3)), d_hat, h, q, v)
    _close(same[0], q)
    _close(same[1], v)


def _loop_gain(M, K2_matrix, K2, Lam, phi, h, kappa=40.0):
    """h λ_max(M̂⁻¹(K2 + Λ/φ)): the sampled velocity loop's gain inside the boundary layer."""
    K = (kappa * M if K2_matrix else np.diag(K2)) + np.diag(Lam / phi)
    return h * float(np.max(np.linalg.eigvals(np.linalg.solve(M, K)).real))


def test_the_boundary_layer_is_what_the_sampled_loop_holds(rng) -> None:
    h = 1e-3
    for _ in range(200):
        n = int(rng.integers(1, 7))
        B = rng.normal(size=(n, n))
        M = 0.05 * B @ B.T + rng.uniform(0.01, 0.5) * np.eye(n)
        K2, Lam = rng.uniform(0.0, 30.0, size=n), rng.uniform(0.0, 2.0, size=n)
        g_star = float(rng.uniform(0.3, 2.0))
        for matrix in (True, False):
            args = (M, matrix, 40.0, K2, Lam, h, g_star, 0.0, 0.005)
            want, got = boundary_layer(*args), law.boundary_layer(*args)
            assert got == pytest.approx(want, rel=1e-10)
            K2_alone = _loop_gain(M, matrix, K2, Lam, math.inf, h)
            if math.isinf(got):  # K2 alone already fills the loop
                assert K2_alone >= g_star * (1 - 1e-12)
                continue
            gain = _loop_gain(M, matrix, K2, Lam, got, h)
            assert gain <= g_star * (1 + 1e-9)  # within what the loop holds...
            if matrix:  # ...exactly at it where K2 = κM̂ (Weyl's bound is then an equality)
                assert gain == pytest.approx(g_star, rel=1e-9)
            assert _loop_gain(M, matrix, K2, Lam, 0.5 * got, h) > gain  # a thinner layer: more
    M, K2, Lam = np.diag([0.5, 0.13]), np.array([20.0, 10.0]), np.ones(2)
    phi = law.boundary_layer(M, False, 40.0, K2, Lam, h, 1.0, 0.0, 0.005)
    # A lighter model needs a wider layer; the first sample and Λ = 0 have none.
    assert law.boundary_layer(0.8 * M, False, 40.0, K2, Lam, h, 1.0, 0.0, 0.005) > phi
    assert math.isinf(law.boundary_layer(M, False, 40.0, K2, Lam, 0.0, 1.0, 0.0, 0.005))
    assert math.isinf(law.boundary_layer(M, False, 40.0, K2, 0 * Lam, h, 1.0, 0.0, 0.005))
    # The noise floor: 3 × what the filter leaves of the velocity noise, σ √(a_v / (2 − a_v)).
    a_v = h / (0.005 + h)
    floor = 3 * 0.5 * math.sqrt(a_v / (2 - a_v))
    assert law.boundary_layer(M, False, 40.0, K2, Lam, h, 1.0, 0.5, 0.005) == \
        pytest.approx(max(phi, floor), rel=1e-12)
    assert floor > phi  # (0.5 rad/s of noise: the floor binds)


def test_the_fixed_layer_rang_on_the_light_exoskeleton_and_the_derived_one_does_not() -> None:
    # Along the reference trajectory (51), with the model 20 % light (mass_error = -0.2): the
    # 0.05 rad/s layer the exoskeleton had takes the sampled loop past its stability edge (2),
    # the derived one keeps it within loop_gain = 1 at every pose.
    from elregion.robot import Robot
    from tests.conftest import EXO_URDF

    light = Robot.from_urdf(EXO_URDF).with_mass_scale(0.8)
    K2, Lam, h = np.array([20.0, 10.0]), np.ones(2), 1e-3
    fixed, derived = [], []
    for t in np.linspace(0.0, 20.0, 81):
        q1 = 0.5 * np.sin(0.8 * t + 1.5 * np.pi)
        M = light.mass_matrix(np.array([q1, q1 + 0.5]))
        fixed.append(_loop_gain(M, False, K2, Lam, 0.05, h))
        phi = law.boundary_layer(M, False, 40.0, K2, Lam, h, 1.0, 1e-3, 0.005)
        derived.append(_loop_gain(M, False, K2, Lam, phi, h))
    assert max(fixed) > 2.0 and max(derived) <= 1.0 + 1e-9


def test_the_pull_scale_holds_the_pulls_stiffness_within_the_loops(rng) -> None:
    for _ in range(200):
        n, m = int(rng.integers(2, 8)), int(rng.integers(1, 4))
        m = min(m, n)
        J = rng.normal(size=(m, n))
        B = rng.normal(size=(n, n))
        M = 0.1 * B @ B.T + 0.05 * np.eye(n)
        K2 = rng.uniform(1.0, 30.0, size=n)
        gain, limit = float(rng.uniform(1.0, 200.0)), float(rng.uniform(0.5, 4.0))
        for matrix in (True, False):
            args = (J, matrix, 40.0, K2, M, gain, limit)
            want, got = pull_scale(*args), law.pull_scale(*args)
            assert got == pytest.approx(want, rel=1e-10)
            assert 0.0 < got <= 1.0
            u, s, vt = np.linalg.svd(J)
            v = vt[0]
            kappa = 40.0 if matrix else float(v @ (K2 * v)) / float(v @ M @ v)
            stiffness = gain * s[0] ** 2
            # The scaled pull's stiffness along v is within limit × the loop's bandwidth there.
            assert got * stiffness <= limit * kappa * (1 + 1e-9)
            if got < 1.0:
                assert got * stiffness == pytest.approx(limit * kappa, rel=1e-9)
    J = rng.normal(size=(2, 3))
    assert law.pull_scale(J, True, 40.0, np.ones(3), np.eye(3), 1e3, math.inf) == 1.0
    assert law.pull_scale(J, True, 40.0, np.ones(3), np.eye(3), 0.0, 1.0) == 1.0


@pytest.mark.parametrize("system", [kp_system, kx_system, table_i_system, table_ii_system,
                                    RegionTuner("external").rule_base,
                                    RegionTuner("internal", rate_scale=0.4).rule_base,
                                    table_i_system.with_inference("min")],
                         ids=lambda s: s.name or "tuner")
def test_the_rule_bases(system, rng) -> None:
    core_system = law.RuleBase2(system.spec())
    (lo1, hi1), (lo2, hi2) = (v.universe for v in system.inputs)
    for _ in range(300):  # the universes and beyond (clamped)
        a = float(rng.uniform(lo1 - 0.3 * (hi1 - lo1), hi1 + 0.3 * (hi1 - lo1)))
        b = float(rng.uniform(lo2 - 0.3 * (hi2 - lo2), hi2 + 0.3 * (hi2 - lo2)))
        assert core_system(a, b) == pytest.approx(float(system(a, b)), rel=1e-13, abs=1e-13)
    assert math.isnan(core_system(math.nan, 0.0))


@pytest.mark.parametrize("with_dq", [False, True])
@pytest.mark.parametrize("sigma", [None, 0.3])
def test_the_per_joint_basis(with_dq, sigma, rng) -> None:
    q_range = np.array([[-1.0, 0.5], [0.2, 2.0], [-3.0, 3.0]])
    dq_range = (-1.0, 1.0)
    ref = JointGaussianBasis(q_range, 6, sigma, dq_range if with_dq else None, sigma)
    basis = law.JointBasis.make(q_range, 6, sigma or 0.0, with_dq, dq_range, sigma or 0.0)
    assert basis.rows == ref.rule_count
    for _ in range(50):
        q, dq = rng.uniform(-4, 4, size=3), rng.uniform(-2, 2, size=3)
        _close(basis(q, dq), ref(q, dq if with_dq else None))


@pytest.mark.parametrize("with_dq", [False, True])
def test_the_full_basis(with_dq, rng) -> None:
    q_range = np.array([[-1.0, 0.5], [0.2, 2.0]])
    specs = [(lo, hi, 4) for lo, hi in q_range] + ([(-1.0, 1.0, 4)] * 2 if with_dq else [])
    ref = FuzzyBasis(specs, None)
    basis = law.FullBasis.make(q_range, 4, 0.0, with_dq, (-1.0, 1.0))
    assert basis.rows == ref.rule_count
    for _ in range(50):
        q, dq = rng.uniform(-2, 3, size=2), rng.uniform(-2, 2, size=2)
        _close(basis(q, dq), ref(np.concatenate([q, dq]) if with_dq else q))


def test_a_regions_push(rng) -> None:
    for _ in range(200):
        n = int(rng.integers(1, 7))
        rho = float(rng.uniform(0.0, 1.3))
        grad = rng.normal(size=n)
        scale, coef = float(rng.choice([1.0, 14.6])), float(rng.uniform(0.1, 10))
        N, cap = int(rng.choice([2, 4])), float(rng.choice([6.0, math.inf]))
        want, pot, _ = region_push(rho, grad, scale, coef, alpha_s=2.0, N=N, push_max=cap)
        got, got_pot = law.region_push(rho, grad, scale, coef, 2.0, N, cap)
        _close(got, want)
        assert got_pot == pytest.approx(pot, rel=1e-13, abs=0.0)


def test_the_tracking_and_internal_potentials(rng) -> None:
    region = TaskSpaceRegion(center=np.array([0.1, -0.2]), a=0.05, a_r=0.09)
    for _ in range(200):
        dx = rng.normal(scale=0.5, size=int(rng.integers(1, 7)))
        for printed in (False, True):
            for Ne, N in ((2, 2), (4, 2), (2, 4)):
                want = tracking_potential(dx, 0.8, 3.0, N=N, Ne=Ne, printed=printed)
                got = law.tracking_potential(dx, 0.8, 3.0, N, Ne, printed)
                for g, w in zip(got, want):
                    _close(g, w)
        x = region.center + rng.normal(scale=0.06, size=2)
        want = internal_task_potential(x, region, 4.0, N=2)
        got = law.internal_task_potential(x, region.spec(), 4.0, 2)
        for g, w in zip(got, want):
            _close(g, w)


def test_the_torque_budget_and_guard(rng) -> None:
    for _ in range(200):
        n = int(rng.integers(1, 7))
        B = rng.normal(size=(n, n))
        M = B @ B.T + 0.1 * np.eye(n)
        K2 = rng.uniform(1, 30, size=n)
        budget = rng.uniform(1, 40, size=n)
        c0 = rng.normal(scale=20, size=n)
        push, pull = rng.normal(scale=2, size=n), rng.normal(scale=2, size=n)
        for matrix in (True, False):
            ref = types.SimpleNamespace(w_A=0.7, K2_matrix=matrix, K2=K2, budget=budget,
                                        p=types.SimpleNamespace(K2_bandwidth=40.0),
                                        _eye_n=np.eye(n))
            cls = type(twin_afrbc())
            ref._torque_image = types.MethodType(cls._torque_image, ref)
            ref._from_image = types.MethodType(cls._from_image, ref)
            w_push, w_pull, w_share = cls._fit_budget(ref, push, pull, c0, M)
            g_push, g_pull, g_share = law.fit_budget(matrix, 40.0, 0.7, K2, M, budget, c0, push,
                                                     pull)
            _close(g_push, w_push)
            _close(g_pull, w_pull, rtol=1e-10, atol=1e-12)
            assert g_share == pytest.approx(w_share, rel=1e-12)
        tau = rng.normal(scale=50, size=n)
        statics = rng.normal(scale=10, size=n)
        fallback = rng.normal(scale=5, size=n)
        limit = rng.uniform(20, 60, size=n)
        if rng.random() < 0.3:  # statics the limits cannot hold: the fallback's turn
            statics[int(rng.integers(n))] = 80.0
        ref = types.SimpleNamespace(torque_limit=limit)
        w_tau, w_scale = type(twin_afrbc())._within_limits(ref, tau, statics, fallback)
        g_tau, g_scale = law.within_limits(tau, statics, fallback, limit)
        _close(g_tau, w_tau)
        assert g_scale == pytest.approx(w_scale, rel=1e-13)


def test_the_virtual_control_and_the_switching_term(rng) -> None:
    for _ in range(100):
        n, m = int(rng.integers(2, 8)), int(rng.integers(1, 4))
        A1, v0, dq_d = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
        eps_x, dx_d = rng.normal(size=m), rng.normal(size=m)
        s = float(eps_x @ dx_d)
        a2 = float(A1 @ A1)
        want = {"min_norm": A1 * (s / (a2 + 0.1)), "simple": dq_d,
                "projected": v0 + A1 * ((s - float(A1 @ v0)) / (a2 + 0.1))}
        want["resolved"] = want["projected"]
        for mode, v in want.items():
            alpha1, got_s = law.virtual_control(mode, A1, eps_x, dx_d, dq_d, v0, 0.1)
            _close(alpha1, v - A1)
            assert got_s == pytest.approx(s, rel=1e-14)
        z2, Lam = rng.normal(scale=0.1, size=n), rng.uniform(0, 2, size=n)
        _close(law.switching(z2, Lam, 0.05), Lam * np.clip(z2 / 0.05, -1.0, 1.0))
        _close(law.switching(z2, Lam, 0.0), Lam * np.sign(z2))


# ---------------------------------------------------------------------------- on an arm's law
def twin_afrbc(setup=None):
    """A reference AFRBC (its class is what the pure-piece tests above borrow methods from)."""
    if setup is None:
        from tests.reference.afrbc import ReferenceAFRBC
        return ReferenceAFRBC.__new__(ReferenceAFRBC)
    return twin(setup.controller)


_CASES = [("exo2dof", "default", {}), ("exo2dof", "default", {"q0": [0.3, 2.95]}),
          ("ur5", "wrist", {}), ("panda", "edge", {}),
          ("exo2dof", "paper", {}),
          ("exo2dof", "default", {"plant__delay": 3, "afrbc__measurement_delay": 3,
                                  "afrbc__feedforward": "fuzzy"})]


@pytest.fixture(scope="module", params=_CASES, ids=lambda c: f"{c[0]}-{c[1]}-{len(c[2])}")
def pair(request, build):
    config, preset, extra = request.param
    setup = build(scenario(config, preset, duration=0.02, **{k: v for k, v in extra.items()}))
    return setup, twin(setup.controller)


def _states_near_the_regions(setup, rng, count=20):
    """Random states around the singular sets (inside and outside their regions)."""
    ctrl = setup.controller
    lo, hi = setup.robot.sample_lower, setup.robot.sample_upper
    out = []
    for i in range(count):
        q = rng.uniform(lo, hi)
        sets = [s for r in ctrl.regions for s in getattr(r, "sets", ())]
        if sets and i % 2 == 0:
            q = sets[i % len(sets)].q + rng.normal(scale=0.1, size=len(q))
        out.append((q, rng.normal(scale=0.5, size=len(q))))
    return out


def test_the_pushes_and_the_inward_part(pair, rng) -> None:
    setup, ref = pair
    ctrl = setup.controller
    r = len(ctrl.regions)
    for q, dq in _states_near_the_regions(setup, rng):
        q_d = q + rng.normal(scale=0.2, size=len(q))
        filtered = np.where(rng.random(r) < 0.5, np.nan, rng.uniform(1, 10, size=r))
        side = rng.normal(size=(r, len(q))) * (rng.random((r, 1)) < 0.5)
        h = 1e-3
        want = ref.pushes(q, dq, h, filtered, side, q_d)
        got = ctrl.law.pushes(q, dq, h, filtered, side, q_d)
        for name in ("push", "rho", "coefficients", "filtered", "side", "weight"):
            _close(got[name], getattr(want, name), rtol=1e-9, atol=1e-11)
        assert got["potential"] == pytest.approx(want.potential, rel=1e-9, abs=1e-12)
        if want.full is not None:
            _close(got["full"], want.full, rtol=1e-9, atol=1e-11)
        motion = rng.normal(size=len(q))
        for band in (False, True):
            _close(law.without_inward(motion, want.rho, want.side, want.weight, band,
                                      ctrl.rp.push_margin, ctrl.gains["push_band"]),
                   ref._without_inward(motion, want, band=band), rtol=1e-9, atol=1e-11)


def test_the_resolved_rate(pair, rng) -> None:
    setup, ref = pair
    ctrl, model = setup.controller, setup.model
    p = ctrl.p
    for q, dq in _states_near_the_regions(setup, rng):
        trajectory_ref = sample_reference(model, setup.trajectory, np.array([0.3])).at(0)
        J = model.update(q, dq, dynamics=False, jacobian_dot=False).J
        dx = rng.normal(scale=0.01, size=model.task.dim)
        pushes = ref.pushes(q, dq, 0.0, np.full(len(ctrl.regions), np.nan),
                            np.zeros((len(ctrl.regions), len(q))), q)
        want = ref._resolved_rate(J, trajectory_ref, dx, pushes)
        got = law.resolved_rate(J, trajectory_ref.dx_d, trajectory_ref.dq_d, dx, pushes.rho,
                                pushes.side, pushes.weight, p.ff_sigma_threshold,
                                p.ff_lambda_max, p.error_rate, ref.redundant,
                                ctrl.rp.push_margin, ctrl.gains["push_band"])
        _close(got, want, rtol=1e-9, atol=1e-11)


def test_the_task_pull_and_its_gains(pair, rng) -> None:
    setup, ref = pair
    ctrl = setup.controller
    mp = int(setup.model.task.position_rows.sum())
    ri = len(ctrl.task_regions)
    for _ in range(30):
        x_pos = rng.normal(scale=0.3, size=mp)
        if ri:
            x_pos = ctrl.task_regions[0].center + rng.normal(scale=0.06, size=mp)
        dx = rng.normal(scale=0.05, size=setup.model.task.dim)
        k_p, k_x = float(rng.uniform(1, 10)), rng.uniform(1, 10, size=ri)
        want = task_pull(dx, x_pos, setup.model.task.position_rows, ctrl.task_regions, k_p, k_x,
                         alpha_x=ctrl.tp.alpha_x, radius=ctrl.tracking_radius, N=ctrl.rp.N,
                         Ne=ctrl.tp.Ne, printed=ctrl.tp.printed)
        pull, potential = ctrl.law.task_pull(dx, x_pos, k_p, k_x)
        _close(pull, want.pull, rtol=1e-11, atol=1e-13)
        assert potential == pytest.approx(want.potential, rel=1e-11, abs=1e-13)
        v_pos = rng.normal(size=mp)
        filtered = np.where(rng.random(ri) < 0.5, np.nan, rng.uniform(1, 10, size=ri))
        k_x_ref, kept_ref = ref._task_region_gains(x_pos, v_pos, 1e-3, filtered)
        k_x_got, kept_got = ctrl.law.task_region_gains(x_pos, v_pos, 1e-3, filtered)
        _close(k_x_got, k_x_ref)
        _close(kept_got, kept_ref)


def test_the_approximator(pair, rng) -> None:
    setup, ref = pair
    ctrl = setup.controller
    if ref.approximator is None:
        pytest.skip("no fuzzy approximator")
    n = setup.model.n
    for q, dq in _states_near_the_regions(setup, rng, 10):
        xi = ctrl.law.basis(q, dq)
        _close(xi, ref.approximator.basis(q, dq), rtol=1e-12, atol=1e-15)
        theta = rng.normal(size=xi.shape)
        theta.flat[::3] = np.sign(theta.flat[::3]) * ref.approximator.theta_max[0]
        z2 = rng.normal(size=n)
        _close(ctrl.law.adaptation_rate(theta, xi, z2), ref.approximator.rate(theta, xi, z2))
        rate = rng.normal(scale=100, size=xi.shape)
        _close(ctrl.law.integrate(theta, rate, 1e-2), ref.approximator.integrate(theta, rate,
                                                                                 1e-2))


def test_each_regions_coefficient_cap(pair) -> None:
    """c ≤ push_stiffness · κ r² / (4 α_s s²): the push's slope at its edge within the loop's."""
    setup, _ = pair
    ctrl = setup.controller
    rp, g = ctrl.rp, ctrl.gains
    caps = ctrl.law.coefficient_max
    assert len(caps) == len(ctrl.regions)
    for region, cap in zip(ctrl.regions, caps):
        if math.isinf(rp.push_stiffness) or rp.N != 2:
            assert math.isinf(cap)
            continue
        spec = region.spec()
        if g["K2_matrix"]:
            kappa = ctrl.p.K2_bandwidth
        else:
            joints = [spec["joint"]] if spec["shape"] in ("joint", "limit") else \
                list(spec.get("joints") or range(setup.model.n)) if spec["shape"] == "value" \
                else list(range(setup.model.n))
            M_home = np.diag(setup.model.mass_matrix(setup.model.q_home))
            kappa = min(g["K2"][j] / M_home[j] for j in joints)
        want = rp.push_stiffness * kappa * region.radius**2 / (4 * rp.alpha_s * region.scale**2)
        assert cap == pytest.approx(want, rel=1e-12)


def test_a_narrow_limit_bands_push_is_no_stiffer_than_the_loop(write_urdf) -> None:
    # The exoskeleton's elbow limited to [0.9, 1.1] rad: a band of 0.05 rad, whose barrier
    # started at 4 α_s / r² = 3200 1/s against the velocity loop's κ = 40 1/s.
    from elregion.scenario.config import Scenario
    from elregion.simulation.build import build
    from tests.conftest import EXO_URDF

    text = EXO_URDF.read_text()
    start = text.index('<joint name="q2"')
    end = text.index("</joint>", start)
    joint = text[start:end].replace('lower="-3.141592653589793" upper="3.141592653589793"',
                                    'lower="0.9" upper="1.1"')
    setup = build(Scenario(urdf=str(write_urdf(text[:start] + joint + text[end:])),
                           duration=0.01))
    ctrl = setup.controller
    upper = next(i for i, r in enumerate(ctrl.regions) if r.spec()["shape"] == "limit"
                 and r.spec()["upper"])
    band = ctrl.regions[upper].radius
    assert band == pytest.approx(0.05)
    r = len(ctrl.regions)
    sizes = []
    for depth in (1e-6, 2e-6):  # just inside the band's edge, 1.1 − 0.05
        q = np.array([0.3, 1.1 - band + depth])
        out = ctrl.law.pushes(q, np.zeros(2), 1e-3, np.full(r, np.nan), np.zeros((r, 2)), q)
        sizes.append(float(np.linalg.norm(out["push"])))
    slope = (sizes[1] - sizes[0]) / 1e-6
    kappa = ctrl.p.K2_bandwidth  # the generic scenario's K2 = κ M̂
    assert slope == pytest.approx(ctrl.rp.push_stiffness * kappa, rel=1e-3)
    uncapped = 4 * ctrl.rp.alpha_s * ctrl.rp.limit_coefficient / band**2
    assert uncapped > 50 * slope  # what it was: 3200 1/s


def test_the_whole_compute_and_advance(pair, rng) -> None:
    """The composition: the core's compute and advance against the reference's, along a few
    samples from random states (the filters and Θ̂ off their initial values)."""
    setup, ref = pair
    ctrl = setup.controller
    t = np.arange(6) * 1e-3
    refs = sample_reference(setup.model, setup.trajectory, t)
    for q0, dq0 in _states_near_the_regions(setup, rng, 6):
        s_core, s_ref = ctrl.initial_state(), ref.initial_state()
        for k in range(len(t)):
            q = q0 + 1e-3 * k * dq0 + rng.normal(scale=1e-4, size=len(q0))
            out_c = ctrl.compute(float(t[k]), q, dq0, s_core, refs.at(k))
            out_r = ref.compute(float(t[k]), q, dq0, s_ref, refs.at(k))
            _close(out_c.tau_raw, out_r.tau_raw, rtol=1e-9,
                   atol=1e-9 * max(1.0, float(np.abs(out_r.tau_raw).max())))
            for name, value in out_r.log.items():
                if name in out_c.log:
                    _close(out_c.log[name], value, rtol=1e-8, atol=1e-9)
            s_core = ctrl.advance(s_core, out_c, 1e-3)
            s_ref = ref.advance(s_ref, out_r, 1e-3)
            _close(s_core.theta, s_ref.theta, rtol=1e-9, atol=1e-11)
            _close(s_core.q_hat, s_ref.q_hat, rtol=1e-12, atol=1e-14)
            _close(s_core.a_hat, s_ref.a_hat, rtol=1e-9, atol=1e-9)
            assert s_core.a_hat.shape == (ctrl.p.measurement_delay + 1, len(q0))


def test_the_guard_holds_the_limits_whenever_the_models_gravity_fits(rng) -> None:
    # A residual wound up past the limits no longer pins the command above them: the guard
    # scales around Ĝ then, and only a gravity the limits cannot hold leaves a joint over.
    for _ in range(200):
        n = int(rng.integers(1, 8))
        limit = rng.uniform(20, 60, size=n)
        gravity = rng.uniform(-0.9, 0.9, size=n) * limit
        statics = gravity + rng.normal(scale=40, size=n)
        tau = statics + rng.normal(scale=100, size=n)
        out, scale = law.within_limits(tau, statics, gravity, limit)
        assert 0.0 <= scale <= 1.0
        assert np.all(np.abs(out) <= limit * (1 + 1e-12))
        if np.all(np.abs(tau) <= limit):
            assert scale == 1.0 and np.array_equal(out, tau)
