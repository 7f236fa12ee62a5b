"""The compiled core against the Python reference: the plant's step and whole closed loops."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from elregion import Robot, core
from elregion.assembly import build
from elregion.config import apply_overrides, load_scenario
from elregion.exceptions import ConfigError
from elregion.plants import make_plant
from elregion.plants.base import rk4
from elregion.sim import simulate


@pytest.fixture(params=["exo2dof", "ur5", "panda"])
def robot(request) -> Robot:
    return Robot.from_name(request.param)


def _plant(robot, monkeypatch, mode, **plant):
    monkeypatch.setenv(core.CORE_ENV, mode)
    sc, _ = load_scenario("exo2dof")
    params = dataclasses.replace(sc.plant, **plant)
    return make_plant(robot, params, dt=0.001, torque_limit=np.asarray(robot.effort))


def test_the_core_is_built_and_used_by_default(robot, monkeypatch) -> None:
    from elregion import _core  # noqa: F401 - the build of `pip install .` must provide it

    assert _plant(robot, monkeypatch, "auto").core is not None
    assert _plant(robot, monkeypatch, "python").core is None


def test_the_compiled_step_is_the_python_step(robot, monkeypatch, rng) -> None:
    robot.model.armature = np.full(robot.n, 0.02)  # the plant's unmodelled rotor inertia
    robot.data = robot.model.createData()
    compiled = _plant(robot, monkeypatch, "compiled", viscous=0.3, coulomb=0.7)
    python = _plant(robot, monkeypatch, "python", viscous=0.3, coulomb=0.7)
    for _ in range(20):
        q = rng.uniform(robot.sample_lower, robot.sample_upper)
        v, tau = rng.normal(size=robot.n), 10 * rng.normal(size=robot.n)
        a_py = python.acceleration(q, v, tau)
        np.testing.assert_allclose(compiled.core.acceleration(q, v, tau), a_py,
                                   rtol=1e-12, atol=1e-10 * max(1.0, np.abs(a_py).max()))
        q_py, v_py = rk4(python._accel, q, v, tau, 1e-3)
        q_c, v_c = compiled.core.rk4(q, v, tau, 1e-3)
        np.testing.assert_allclose(q_c, q_py, rtol=0, atol=1e-13)
        np.testing.assert_allclose(v_c, v_py, rtol=1e-12, atol=1e-10)


@pytest.mark.parametrize("config, preset", [("exo2dof", "default"), ("ur5", "stretch"),
                                            ("panda", "reach")])
def test_a_closed_loop_on_the_core_is_the_python_loop(config, preset, monkeypatch) -> None:
    sc, _ = load_scenario(config, preset)
    sc = apply_overrides(sc, {"duration": 0.3, "singularities.samples": 24})
    runs = {}
    for mode in ("python", "compiled"):
        monkeypatch.setenv(core.CORE_ENV, mode)
        setup = build(sc, preset)
        assert (setup.plant.core is None) == (mode == "python")
        runs[mode] = simulate(setup)
    a, b = runs["python"], runs["compiled"]
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.dq, a.dq, rtol=0, atol=1e-9)
    ma, mb = a.metrics(), b.metrics()
    for key, value in ma.items():
        if isinstance(value, float) and np.isfinite(value):
            assert mb[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
        else:
            assert mb[key] == value, key


def test_a_joint_the_core_lacks_runs_in_python(monkeypatch) -> None:
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    monkeypatch.setenv(core.CORE_ENV, "auto")
    assert core.plant_core(model, np.zeros(3), np.zeros(3), 0.01) is None
    monkeypatch.setenv(core.CORE_ENV, "compiled")
    with pytest.raises(ConfigError, match="JointModelSpherical"):
        core.plant_core(model, np.zeros(3), np.zeros(3), 0.01)


def test_the_mode_is_checked(monkeypatch) -> None:
    monkeypatch.setenv(core.CORE_ENV, "fast")
    with pytest.raises(ConfigError, match="ELREGION_CORE='fast'"):
        core.core_mode()


def test_a_missing_extension_is_one_notice_then_python(monkeypatch, capsys) -> None:
    import builtins

    real = builtins.__import__

    def no_core(name, globals=None, locals=None, fromlist=(), level=0):
        if name == "elregion" and fromlist and "_core" in fromlist:
            raise ImportError("no module named elregion._core")
        return real(name, globals, locals, fromlist, level)

    monkeypatch.setattr(builtins, "__import__", no_core)
    monkeypatch.setattr(core, "_noticed", False)
    monkeypatch.setenv(core.CORE_ENV, "auto")
    assert core.load_core() is None and core.load_core() is None
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "compiled core is not available" in err[0]
    monkeypatch.setenv(core.CORE_ENV, "compiled")
    with pytest.raises(ConfigError, match="cannot be imported"):
        core.load_core()
