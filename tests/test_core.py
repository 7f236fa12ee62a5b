"""The compiled core against the Python reference of every law (tests/reference): the plant's
step, the arm's terms, and whole closed loops in which only the law differs.

The simulator has one loop, the core's. A reference law joins it through the loop's trampoline
(as any Python controller does), so each comparison below runs the same loop twice: once with
the core's law, once with the readable Python statement of that law.
"""

from __future__ import annotations

import dataclasses
import threading

import numpy as np
import pytest

from elregion import Robot, core
from elregion.plants import make_plant
from elregion.plants.base import rk4
from elregion.scenario.config import apply_overrides, load_scenario
from elregion.simulation.build import build
from elregion.simulation.loop import simulate
from tests.reference import twin
from tests.reference.plant import ReferencePlant


@pytest.fixture(params=["exo2dof", "ur5", "panda"])
def robot(request) -> Robot:
    return Robot.from_name(request.param)


def _plants(robot, **plant):
    sc, _ = load_scenario("exo2dof")
    params = dataclasses.replace(sc.plant, **plant)
    limit = np.asarray(robot.effort)
    return (make_plant(robot, params, dt=0.001, torque_limit=limit),
            ReferencePlant(robot, params, 0.001, limit))


def test_the_compiled_step_is_the_python_step(robot, rng) -> None:
    robot.model.armature = np.full(robot.n, 0.02)  # the plant's unmodelled rotor inertia
    compiled, python = _plants(robot, viscous=0.3, coulomb=0.7)
    for _ in range(20):
        q = rng.uniform(robot.sample_lower, robot.sample_upper)
        v, tau = rng.normal(size=robot.n), 10 * rng.normal(size=robot.n)
        a_py = python.acceleration(q, v, tau)
        np.testing.assert_allclose(compiled.acceleration(q, v, tau), a_py,
                                   rtol=1e-12, atol=1e-10 * max(1.0, np.abs(a_py).max()))
        q_py, v_py = rk4(python.acceleration, q, v, tau, 1e-3)
        q_c, v_c = compiled.substep(q, v, tau)
        np.testing.assert_allclose(q_c, q_py, rtol=0, atol=1e-13)
        np.testing.assert_allclose(v_c, v_py, rtol=1e-12, atol=1e-10)


def test_a_plant_written_in_python_runs_the_same_loop(monkeypatch) -> None:
    """The reference plant (RK4 in numpy) through the plant trampoline against the core's
    Pinocchio engine, with the stops acting: the same run to rounding."""
    sc, _ = load_scenario("exo2dof", "default")
    sc = apply_overrides(sc, {"controller": "transpose", "duration": 0.6, "plant.substeps": 2,
                              "plant.tau_ext": [60.0, -40.0], "plant.tau_ext_window": [0.1, 0.5]})
    setup = build(sc, "default")
    native = simulate(setup)
    reference = ReferencePlant(setup.robot, sc.plant, sc.dt, setup.torque_limit)
    python = simulate(dataclasses.replace(setup, plant=reference))
    assert float(np.max(native.joint_limit_excess)) > 0.0  # the stops acted
    _same_run(python, native)


def test_a_missing_extension_is_a_clear_error(monkeypatch) -> None:
    import builtins

    from elregion.exceptions import ConfigError

    real = builtins.__import__

    def no_core(name, globals=None, locals=None, fromlist=(), level=0):
        if name == "elregion" and fromlist and "_core" in fromlist:
            raise ImportError("no module named elregion._core")
        return real(name, globals, locals, fromlist, level)

    monkeypatch.setattr(builtins, "__import__", no_core)
    with pytest.raises(ConfigError, match="pip install"):
        core.load_core()


# --------------------------------------------------------------------------- the laws' loops
def _bundled_presets() -> list:
    """Every bundled (config, preset); all but the reference case are slow tests."""
    from elregion.scenario.config import bundled_configs
    from elregion.scenario.yaml_reader import read_yaml

    out = []
    for name, path in sorted(bundled_configs().items()):
        presets = read_yaml(path).get("presets") or {}
        out += [pytest.param(name, preset, marks=() if (name, preset) == ("exo2dof", "default")
                             else pytest.mark.slow) for preset in presets]
    return out


def _both_paths(sc, preset, monkeypatch=None):
    """The same setup run with the Python reference of its law and with the core's law."""
    setup = build(sc, preset)
    compiled = simulate(setup)
    python = simulate(dataclasses.replace(setup, controller=twin(setup.controller)))
    return python, compiled


BOUNDED_METRICS = {"torque_alternation"}  # dimensionless, in [−1, 1]


def _same_run(a, b, *, atol: float = 1e-9) -> None:
    assert a.diverged == b.diverged and a.diverged_at == b.diverged_at
    assert a.t.shape == b.t.shape
    for name in ("q", "dq", "x", "p", "tau", "tau_cmd", "gravity", "s", "rho",
                 "joint_limit_excess"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-9, atol=atol,
                                   err_msg=name)
    if a.orientation_error is not None:
        np.testing.assert_allclose(b.orientation_error, a.orientation_error, rtol=1e-9,
                                   atol=atol)
    assert set(a.channels) == set(b.channels)
    for name, values in a.channels.items():
        np.testing.assert_allclose(b.channels[name], values, rtol=1e-9, atol=atol, err_msg=name)
    ma, mb = a.metrics(), b.metrics()
    assert set(ma) == set(mb)
    for key, value in ma.items():
        if isinstance(value, float) and np.isfinite(value):
            # A correlation in [−1, 1] near 0 is a ratio of sums that cancel (TIAGo dual's
            # torque_alternation, −0.0019, from torques that agree to 1e-13 relative): 1e-9
            # of its range, not of its value.
            floor = 1e-9 if key in BOUNDED_METRICS else 1e-12
            assert mb[key] == pytest.approx(value, rel=1e-9, abs=floor), key
        else:
            assert mb[key] == value, key


@pytest.mark.slow
@pytest.mark.parametrize("config, preset", [("ur5", "stretch"), ("panda", "reach")])
def test_pinv_runs_the_same_on_the_compiled_loop(config, preset, monkeypatch) -> None:
    sc, _ = load_scenario(config, preset)
    sc = apply_overrides(sc, {"controller": "pinv", "duration": 0.25,
                              "singularities.samples": 24})
    _same_run(*_both_paths(sc, preset, monkeypatch))


def test_delay_noise_disturbance_and_stops_run_the_same(monkeypatch) -> None:
    sc, _ = load_scenario("exo2dof", "default")
    sc = apply_overrides(sc, {"controller": "transpose", "duration": 0.6, "plant.delay": 2,
                              "plant.substeps": 2, "plant.tau_ext": [60.0, -40.0],
                              "plant.tau_ext_window": [0.1, 0.5], "plant.noise_q": 1e-3})
    python, compiled = _both_paths(sc, "default", monkeypatch)
    assert float(np.max(python.joint_limit_excess)) > 0.0  # the stops acted
    _same_run(python, compiled)


def test_a_diverging_run_stops_at_the_same_sample(monkeypatch) -> None:
    sc, _ = load_scenario("exo2dof", "default")
    sc = apply_overrides(sc, {"controller": "dls", "duration": 0.5, "dls.kp": 1e5, "dls.kd": 0.0,
                              "plant.torque_limit": 1e30})
    python, compiled = _both_paths(sc, "default", monkeypatch)
    assert python.diverged and compiled.diverged
    assert compiled.diverged_at == python.diverged_at and len(compiled.t) == len(python.t)
    calm = len(python.t) // 2  # before the state runs away (rounding then grows with it)
    assert calm > 50
    np.testing.assert_allclose(compiled.q[:calm], python.q[:calm], rtol=0, atol=1e-9)


def test_a_subclass_runs_its_own_code_always() -> None:
    """A subclass of a built-in that replaces any method of the contract runs it (through the
    trampoline), in the simulator and in step; one that replaces nothing runs the core's law."""
    from elregion.controllers import AFRBC

    calls = []

    class Damped(AFRBC):  # overrides compute: its own torque, always
        def compute(self, t, q, dq, state, ref=None):
            calls.append(t)
            out = super().compute(t, q, dq, state, ref)
            return out._replace(tau=0.5 * out.tau, tau_raw=0.5 * out.tau_raw)

    class Named(AFRBC):  # overrides nothing of the law
        pass

    sc, _ = load_scenario("exo2dof", "default")
    sc = apply_overrides(sc, {"duration": 0.05})
    setup = build(sc, "default")
    c = setup.controller
    args = (c.model, c.regions, c.task_regions, c.rp, c.tp, c.p)
    kw = {"q_range": c.q_range, "torque_limit": c.torque_limit}
    damped, named = Damped(*args, **kw), Named(*args, **kw)
    assert named._builtin_law() is not None and damped._builtin_law() is None
    base = simulate(setup)
    run = simulate(dataclasses.replace(setup, controller=damped))
    assert len(calls) == len(base.t)  # the subclass's compute ran at every sample
    np.testing.assert_allclose(run.tau_cmd[0], 0.5 * base.tau_cmd[0], rtol=1e-12)
    _same_run(simulate(dataclasses.replace(setup, controller=named)), base, atol=0.0)
    damped.set_trajectory(setup.trajectory)
    c.set_trajectory(setup.trajectory)
    calls.clear()
    q, dq = setup.q0, np.zeros(2)
    np.testing.assert_allclose(damped.step(0.0, q, dq), 0.5 * c.step(0.0, q, dq), rtol=1e-12)
    assert calls == [0.0]


def test_the_arm_terms_are_the_python_terms(robot, rng) -> None:
    arm = core.arm(robot)
    for _ in range(5):
        q = rng.uniform(robot.sample_lower, robot.sample_upper)
        dq = rng.normal(size=robot.n)
        terms, got = robot.update(q, dq), arm.terms(q, dq)
        for name in ("p", "R", "x", "J", "dJ", "M", "C", "G"):
            want = getattr(terms, name)
            np.testing.assert_allclose(got[name], want, rtol=1e-12,
                                       atol=1e-12 * max(1.0, float(np.abs(want).max())),
                                       err_msg=name)


# ------------------------------------------------------ every preset, and AFRBC in the core
@pytest.mark.parametrize("config, preset", _bundled_presets())
@pytest.mark.parametrize("controller", ["afrbc", "region", "dls", "transpose", "servo"])
def test_every_preset_runs_the_same_on_the_compiled_loop(config, preset, controller,
                                                        monkeypatch) -> None:
    """Every bundled preset and controller runs compiled (the paper's included) and agrees."""
    sc, _ = load_scenario(config, preset)
    sc = apply_overrides(sc, {"controller": controller, "duration": 0.25,
                              "singularities.samples": 24})
    _same_run(*_both_paths(sc, preset, monkeypatch))


def test_the_paper_preset_runs_the_same(monkeypatch) -> None:
    """Tables I/II on (q2, q̇2), the 1296-rule approximator on (q, q̇), the printed law, the
    2.3e7 N·m spike at the start: its first 0.5 s (the slow tests run all 20 s)."""
    sc, _ = load_scenario("exo2dof", "paper")
    sc = apply_overrides(sc, {"duration": 0.5})
    python, compiled = _both_paths(sc, "paper", monkeypatch)
    assert np.nanmax(np.abs(python.tau_cmd)) > 1e6  # the spike
    _same_run(python, compiled)


@pytest.mark.slow
def test_the_whole_paper_run_is_the_same(monkeypatch) -> None:
    sc, _ = load_scenario("exo2dof", "paper")
    _same_run(*_both_paths(sc, "paper", monkeypatch))


_SLOW = pytest.mark.slow


@pytest.mark.parametrize("overrides", [
    # Two runs in the default suite, each with several options off the default path ...
    # (not K2 = κM̂ with the filtered α̇1 together: that arm chatters at its torque limit,
    # 7000 N·m/s, and a change in the last bit of κ moves the Python run 3e-5 rad by 0.2 s)
    {"afrbc.inputs": "q_dq", "afrbc.alpha_dot": "filtered", "plant.delay": 1,
     "afrbc.leakage": 0.01},
    {"afrbc.K2": None, "afrbc.Lambda": None, "regions.tuning": "off",
     "task_space.tune_kp": False},
    # The delay-aware filter's prediction and the derived boundary layer on a light model.
    {"plant.delay": 3, "afrbc.measurement_delay": 3, "mass_error": -0.5},
    # ... and each option alone in the slow tests.
    pytest.param({"regions.tuning": "off"}, marks=_SLOW),
    pytest.param({"afrbc.K2": None, "afrbc.Lambda": None}, marks=_SLOW),
    pytest.param({"afrbc.alpha_dot": "filtered"}, marks=_SLOW),
    pytest.param({"afrbc.alpha1": "min_norm"}, marks=_SLOW),
    pytest.param({"afrbc.alpha1": "projected"}, marks=_SLOW),
    pytest.param({"afrbc.alpha1": "simple"}, marks=_SLOW),
    pytest.param({"afrbc.feedforward": "fuzzy"}, marks=_SLOW),
    pytest.param({"afrbc.feedforward": "nominal"}, marks=_SLOW),
    pytest.param({"afrbc.inputs": "q_dq"}, marks=_SLOW),
    pytest.param({"afrbc.boundary_layer": 0.0}, marks=_SLOW),
    pytest.param({"afrbc.velocity_filter": 0.0}, marks=_SLOW),
    pytest.param({"afrbc.position_bandwidth": float("inf")}, marks=_SLOW),
    pytest.param({"afrbc.torque_budget": False, "afrbc.torque_guard": False}, marks=_SLOW),
    pytest.param({"afrbc.error_rate": 0.0}, marks=_SLOW),
    pytest.param({"task_space.tune_kp": False, "task_space.tune_kx": False}, marks=_SLOW),
    pytest.param({"task_space.printed": True, "task_space.pull_max": float("inf")},
                 marks=_SLOW),
    pytest.param({"regions.pull_yields": False}, marks=_SLOW),
    pytest.param({"plant.delay": 2, "plant.armature": 0.02}, marks=_SLOW),
    pytest.param({"regions.tuning": "tables"}, marks=_SLOW),
    pytest.param({"afrbc.approximator": "full", "afrbc.sets": 4}, marks=_SLOW),
    pytest.param({"afrbc.approximator": "full", "afrbc.inputs": "q_dq", "afrbc.sets": 3},
                 marks=_SLOW),
    pytest.param({"afrbc.leakage": 0.003}, marks=_SLOW),
    pytest.param({"afrbc.boundary_layer": 0.05}, marks=_SLOW),
    pytest.param({"regions.push_stiffness": float("inf"),
                  "task_space.pull_stiffness": float("inf")}, marks=_SLOW),
    pytest.param({"afrbc.measurement_delay": 2, "plant.delay": 2,
                  "afrbc.feedforward": "fuzzy"}, marks=_SLOW),
], ids=lambda o: ",".join(f"{k}={v}" for k, v in o.items()))
def test_afrbc_options_run_the_same_on_the_compiled_loop(overrides, monkeypatch) -> None:
    sc, _ = load_scenario("exo2dof", "default")
    sc = apply_overrides(sc, {"duration": 0.4, **overrides})
    _same_run(*_both_paths(sc, "default", monkeypatch))


@pytest.mark.slow
def test_the_paper_region_function_runs_the_same(monkeypatch) -> None:
    """f = 1/d² − 1/b² (``regions.normalized: false``), over its first 0.25 s.

    From t ≈ 0.25 s this arm hovers at the edge of the push band, where the push switches on
    and off from one sample to the next, and a difference in the last bit (numpy's and
    Eigen's sums differ there) grows about tenfold every 10 ms: the Python path with α_s
    changed by one part in 1e15 drifts from itself just as far (1.2e-9 rad at 0.4 s, as the
    two paths do), so agreement to 1e-9 holds until then.
    """
    sc, _ = load_scenario("exo2dof", "default")
    sc = apply_overrides(sc, {"duration": 0.25, "regions.normalized": False})
    _same_run(*_both_paths(sc, "default", monkeypatch))


def test_the_internal_region_and_its_task_region_run_the_same(monkeypatch) -> None:
    """A start folded near q2 = π: the internal region's push and the task region's gate.

    The task region of q2 = π (an inner boundary) is the controller's only where the reference
    may not pass through that set: ``pass_through: interior``.
    """
    sc, _ = load_scenario("exo2dof", "default")
    sc = apply_overrides(sc, {"duration": 0.4, "q0": [0.3, 2.95],
                              "regions.pass_through": "interior"})
    python, compiled = _both_paths(sc, "default", monkeypatch)
    assert np.nanmin(python.rho[:, [k == "internal" for k in python.region_kinds]]) < 1.0
    _same_run(python, compiled)


def test_the_sampled_reference_is_the_python_one(robot) -> None:
    from elregion.trajectories import JointTrajectory, sample_reference

    t = np.linspace(0.0, 2.0, 41)
    n = robot.n
    trajectory = JointTrajectory(robot.q_home, 0.3 * (robot.sample_upper - robot.sample_lower),
                                 np.full(n, 0.7), np.linspace(0.0, 1.0, n))
    ref = sample_reference(robot, trajectory, t)
    q_d, dq_d, ddq_d = trajectory(t)
    for k in range(len(t)):  # the same terms as Robot.update computes them in Python
        terms = robot.update(q_d[k], dq_d[k], dynamics=False, jacobian_dot=True)
        want = {"p_d": terms.p, "R_d": terms.R, "x_d": terms.x, "dx_d": terms.J @ dq_d[k],
                "ddx_d": terms.J @ ddq_d[k] + terms.dJ @ dq_d[k]}
        for name, value in want.items():
            np.testing.assert_allclose(getattr(ref, name)[k], value, rtol=1e-12, atol=1e-12,
                                       err_msg=name)


def test_the_kinematic_hessian_and_the_measure_gradient_are_the_python_ones(robot, rng) -> None:
    from elregion.singular.measure import SingularityMeasure

    arm = core.arm(robot)
    kinds = ["sigma_min", "manipulability"] + (["abs_det"] if robot.task.dim == robot.n else [])
    for _ in range(5):
        q = rng.uniform(robot.sample_lower, robot.sample_upper)
        J, H = robot.jacobian_and_hessian(q)
        J_c, H_c = arm.jacobian_and_hessian(q)
        np.testing.assert_allclose(J_c, J, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(H_c.reshape(H.shape), H, rtol=1e-12, atol=1e-13)
        for kind in kinds:
            s, g = SingularityMeasure(robot, kind).value_and_gradient(q)
            s_c, g_c = arm.measure_and_gradient(kind, q)
            assert s_c == pytest.approx(s, rel=1e-11, abs=1e-14), kind
            np.testing.assert_allclose(g_c, g, rtol=1e-9,
                                       atol=1e-11 * max(1.0, float(np.abs(g).max())),
                                       err_msg=kind)


def _snake_urdf(n: int) -> str:
    """A spatial chain of n revolute joints, axes alternating z and y, 5 cm apart."""
    parts = ['<?xml version="1.0"?>\n<robot name="snake">', '<link name="base"/>']
    parent = "base"
    for i in range(1, n + 1):
        axis = "0 0 1" if i % 2 else "0 1 0"
        parts.append(f'<joint name="j{i}" type="revolute"><parent link="{parent}"/>'
                     f'<child link="l{i}"/><origin xyz="{0.05 if i > 1 else 0.0} 0 0"/>'
                     f'<axis xyz="{axis}"/><limit lower="-3" upper="3" effort="50" velocity="5"/>'
                     '</joint>')
        parts.append(f'<link name="l{i}"><inertial><origin xyz="0.025 0 0"/><mass value="0.1"/>'
                     '<inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/>'
                     '</inertial></link>')
        parent = f"l{i}"
    return "\n".join(parts + ["</robot>"])


def test_the_measure_of_an_arm_of_more_joints_than_the_inline_storage_is_numpys(write_urdf,
                                                                               rng) -> None:
    """34 joints, a 6 × 34 Jacobian: past the inline matrices (32), the core reduces J by a QR
    to its 6 × 6 triangle before the SVD; the singular values are still numpy's."""
    robot = Robot.from_urdf(write_urdf(_snake_urdf(34)))
    arm = core.arm(robot)
    for _ in range(5):
        q = rng.uniform(robot.sample_lower, robot.sample_upper)
        J = robot.jacobian_and_hessian(q)[0]
        assert J.shape == (6, 34)
        sv = np.linalg.svd(J, compute_uv=False)
        assert arm.measure("sigma_min", q) == pytest.approx(sv[-1], rel=1e-12)
        assert arm.measure("manipulability", q) == pytest.approx(np.prod(sv), rel=1e-12)


def test_a_redundant_arm_near_its_stretched_set_runs_the_same(write_urdf, monkeypatch) -> None:
    """A planar 3R arm (n = 3 > m = 2) started by its stretched set {q2 = 0, q3 = 0}.

    The null-space projection of the push and posture, the value region q_D = c_D, the
    coupled sets' measure region and the redundant resolved rate all act in this run.
    """
    from elregion.regions import MeasureRegion, ValueRegion
    from tests.conftest import planar_urdf

    path = write_urdf(planar_urdf([0.3, 0.25, 0.2]))
    sc, _ = load_scenario("generic")
    sc = apply_overrides(sc, {"urdf": str(path), "duration": 0.4, "q0": [0.2, 0.03, 0.02],
                              "singularities.samples": 48})
    python, compiled = _both_paths(sc, "custom", monkeypatch)
    regions = build(sc).controller.regions
    kinds = {type(r) for r in regions}
    assert ValueRegion in kinds
    inside = np.nanmin(python.rho, axis=0) < 1.0
    assert any(isinstance(r, ValueRegion) and hit for r, hit in zip(regions, inside))
    if MeasureRegion in kinds:
        assert any(isinstance(r, MeasureRegion) and hit for r, hit in zip(regions, inside))
    _same_run(python, compiled)


@pytest.mark.slow
def test_every_zoo_robot_runs_the_same_on_the_compiled_loop(monkeypatch) -> None:
    """Every fixed-base arm the zoo loads, on the generic scenario, AFRBC, DLS and servo, both
    paths."""
    from elregion.robot.names import known_robot_names
    from elregion.zoo.robots import list_robots

    listing = list_robots(known_robot_names())
    assert len(listing.names) >= 20
    for name in listing.names:
        for controller in ("afrbc", "dls", "servo"):
            sc, _ = load_scenario("generic")
            sc = apply_overrides(sc, {"robot": name, "controller": controller,
                                      "duration": 0.25, "singularities.samples": 24})
            python, compiled = _both_paths(sc, "custom", monkeypatch)
            try:
                _same_run(python, compiled)
            except AssertionError as e:
                raise AssertionError(f"{name}, {controller}: {e}") from None


@pytest.mark.slow
def test_the_servo_probe_runs_the_same(monkeypatch) -> None:
    """The Panda's reach brings κ into (17, 30) from t ≈ 2.47 s: the probe decides the scale."""
    sc, _ = load_scenario("panda", "reach")
    sc = apply_overrides(sc, {"controller": "servo", "duration": 2.7})
    python, compiled = _both_paths(sc, "reach", monkeypatch)
    kappa = python.channels["condition_number"]
    assert np.sum((kappa > 17.0) & (kappa < 30.0)) > 100
    _same_run(python, compiled)


def test_an_arm_beyond_the_core_is_refused_clearly() -> None:
    """The core's AFRBC works on inline vectors of at most MAX_JOINTS joints."""
    limit = core.load_core().MAX_JOINTS
    assert limit >= 32
    chain = Robot.from_urdf(_chain(limit + 1), frame="tip", task="position")
    sc, _ = load_scenario("generic")
    with pytest.raises(ValueError, match=f"at most {limit} joints"):
        build(apply_overrides(sc, {"duration": 0.01, "singularities.samples": 2}), robot=chain)


def test_the_largest_full_basis_runs() -> None:
    """100 sets per input, the schema's largest (here 10 000 rules over q of a 2-joint arm)."""
    sc, _ = load_scenario("exo2dof", "default")
    sc = apply_overrides(sc, {"duration": 0.02, "afrbc.approximator": "full", "afrbc.sets": 100})
    setup = build(sc, "default")
    assert setup.controller.rule_count == 10_000
    assert simulate(setup).metrics()["diverged"] is False


def test_the_core_refuses_a_malformed_spec() -> None:
    from elregion.controllers.afrbc import afrbc_setup

    sc, _ = load_scenario("exo2dof", "default")
    setup = build(sc, "default")
    c, mod = setup.controller, core.load_core()
    model = core.arm_model(setup.model)

    def spec(**region_changes):
        out = afrbc_setup(c.model, c.regions, c.task_regions, c.rp, c.tp, c.p, c.torque_limit,
                          c.q_range)
        out["push_regions"] = [{**out["push_regions"][0], **region_changes}]
        return out

    assert mod.AFRBCLaw(model, spec()) is not None
    for change in ({"shape": "value", "joints": [1, 1], "values": [0.0, 0.0],
                    "revolutes": [True, True]},  # a joint twice
                   {"shape": "ball"}, {"radius": -1.0}, {"joint": 7},
                   {"shape": "measure", "measure": "volume", "s_b": 1.0, "joints": [],
                    "values": []}):
        with pytest.raises(ValueError):
            mod.AFRBCLaw(model, spec(**change))
    bad = spec()
    bad["afrbc"] = {**bad["afrbc"], "alpha1": "fastest"}
    with pytest.raises(ValueError, match="alpha1=fastest: expected one of min_norm"):
        mod.AFRBCLaw(model, bad)


def _chain(n: int) -> str:
    """A URDF of an n-joint serial chain (alternating axes) ending in a frame 'tip'."""
    import tempfile

    links = ['<link name="base"/>']
    for i in range(n):
        parent = "base" if i == 0 else f"l{i - 1}"
        axis = ("0 0 1", "0 1 0", "1 0 0")[i % 3]
        links.append(
            f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="0 0 0.1"/><axis xyz="{axis}"/>'
            f'<limit lower="-2" upper="2" effort="50" velocity="5"/></joint>'
            f'<link name="l{i}"><inertial><origin xyz="0 0 0.05"/><mass value="0.5"/>'
            f'<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>'
            f'</inertial></link>')
    links.append(f'<joint name="tipj" type="fixed"><parent link="l{n - 1}"/>'
                 '<child link="tip"/><origin xyz="0 0 0.1"/></joint><link name="tip"/>')
    f = tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False)
    f.write('<?xml version="1.0"?><robot name="chain">' + "".join(links) + "</robot>")
    f.close()
    return f.name


def test_threads_on_one_setup_get_the_serial_result() -> None:
    """Each run takes its own copies of the controller's state and of every workspace."""
    from concurrent.futures import ThreadPoolExecutor

    sc, _ = load_scenario("exo2dof", "default")
    setup = build(apply_overrides(sc, {"duration": 5.0}), "default")
    serial = simulate(setup)
    with ThreadPoolExecutor(4) as pool:
        runs = list(pool.map(simulate, [setup] * 4))
    for run in runs:
        assert run.diverged is False
        _same_run(run, serial, atol=0.0)
    assert threading.active_count() >= 1


WRIST = """<?xml version="1.0"?>
<robot name="wrist">
  <link name="base"/>
""" + "".join(
    f'''  <joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>
    <origin xyz="0 0 0"/><axis xyz="{axis}"/>
    <limit lower="-1.5" upper="1.5" effort="20" velocity="5"/></joint>
  <link name="l{i}"><inertial><origin xyz="0 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
''' for i, parent, axis in ((1, "base", "0 0 1"), (2, "l1", "0 1 0"), (3, "l2", "1 0 0"))
) + "</robot>\n"


def test_a_frame_that_only_turns_runs_afrbc_on_both_paths(tmp_path, monkeypatch) -> None:
    """A spherical wrist's centre as a pose task: no translation rows, reach 0 (the tracking
    region takes the task length instead of 1.6 × a reach of 0, which divided by zero)."""
    path = tmp_path / "wrist.urdf"
    path.write_text(WRIST)
    sc, _ = load_scenario("generic")
    sc = apply_overrides(sc, {"urdf": str(path), "task": "pose", "duration": 1.0})
    python, compiled = _both_paths(sc, "custom", monkeypatch)
    metrics = python.metrics()
    assert metrics["diverged"] is False and metrics["orientation_rmse_rad"] < 1e-3
    _same_run(python, compiled)


_MALLOC_COUNTER = r"""
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stddef.h>
static unsigned long count = 0;
static void* (*real_malloc)(size_t) = 0;
void* malloc(size_t n) {
  if (!real_malloc) real_malloc = (void* (*)(size_t))dlsym(RTLD_NEXT, "malloc");
  __atomic_add_fetch(&count, 1, __ATOMIC_RELAXED);
  return real_malloc(n);
}
unsigned long elregion_malloc_count(void) { return count; }
"""

_COUNT_STEPS = r"""
import ctypes, json, sys
from elregion.simulation.build import build
from elregion.scenario.config import apply_overrides, load_scenario
from elregion.simulation.loop import simulate
from elregion.trajectories import sample_reference
counter = ctypes.CDLL(None).elregion_malloc_count
counter.restype = ctypes.c_ulong
out = {}
for config, preset in (("exo2dof", "default"), ("panda", "reach")):
    sc, _ = load_scenario(config, preset)
    setup = build(apply_overrides(sc, {"duration": 0.5}), preset)
    run = simulate(setup)
    fast = setup.controller.core_law()
    ref = sample_reference(setup.robot, setup.trajectory, run.t).at(300)
    args = (float(run.t[300]), run.q[300], run.dq[300],
            (ref.q_d, ref.dq_d, ref.ddq_d, ref.p_d, ref.R_d, ref.x_d, ref.dx_d, ref.ddx_d))
    fast.time_compute(*args, 1)
    c0 = counter(); fast.time_compute(*args, 1); c1 = counter()
    fast.time_compute(*args, 1001); c2 = counter()
    out[config] = ((c2 - c1) - (c1 - c0)) / 1000  # per step, the call's own overhead removed
print(json.dumps(out))
"""


@pytest.mark.slow
def test_a_compiled_afrbc_step_allocates_no_heap_memory(tmp_path) -> None:
    """malloc counted by an LD_PRELOAD shim around 1000 compiled steps: none on the
    exoskeleton; on the Panda (a measure region) only inside the region's gradient, so none at
    a state outside it (sample 300 of `reach`)."""
    import json
    import os
    import shutil
    import subprocess
    import sys

    from tests.conftest import ROOT

    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler for the malloc counter")
    src = tmp_path / "counter.c"
    src.write_text(_MALLOC_COUNTER)
    lib = tmp_path / "libcounter.so"
    subprocess.run([cc, "-O2", "-shared", "-fPIC", str(src), "-o", str(lib), "-ldl"], check=True)
    env = dict(os.environ, LD_PRELOAD=str(lib),
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, "-c", _COUNT_STEPS], capture_output=True, text=True,
                          env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    counts = json.loads(proc.stdout.strip().splitlines()[-1])
    assert counts == {"exo2dof": 0.0, "panda": 0.0}, counts
