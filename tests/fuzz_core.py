"""Drive every binding of ``elregion._core`` with inputs a careless or hostile caller could pass.

Run as ``python -m tests.fuzz_core [--config=ur5] GROUP`` (``tests/test_bindings.py`` does, in a
subprocess): each call of the group is made first with good arguments (taken from the bundled
config's default setup, the exoskeleton's unless named), then once for every bad variant of one
argument at a time — empty, short and long arrays, NaN, ±inf and ±1e308 entries, wrong shapes,
negative and 2³¹-sized integers, unknown names, missing and mistyped dictionary keys, nested one to
three levels deep. A call may return or raise; it must never take the process down. The script
prints, per call, the outcome and a digest of what it returned: ``test_bindings`` runs it twice
with glibc filling fresh heap memory with different bytes (``MALLOC_PERTURB_``) and compares the
digests, so a result that depends on memory nobody wrote is caught. Before each call its name is
printed and flushed, so a crash names the call that caused it.
"""

from __future__ import annotations

import hashlib
import math
import sys
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

BAD_FLOATS = (math.nan, math.inf, -math.inf, -1.0, 0.0, 1e308, -1e308, 5e-324)
BAD_INTS = (-1, 0, 2**31 - 1, 2**31, 2**62)
NESTING = 3

_out = sys.stdout


def _arrays(a: np.ndarray) -> Iterator[tuple[str, Any]]:
    if a.ndim == 1:
        size = len(a)
        yield "empty", np.zeros(0)
        if size > 1:
            yield "short", np.zeros(size - 1)
        yield "long", np.zeros(size + 1)
        yield "huge", np.zeros(size + 100_000)
    else:
        r, c = a.shape
        yield "0x0", np.zeros((0, 0))
        yield "rows-1", np.zeros((max(r - 1, 0), c))
        yield "rows+1", np.zeros((r + 1, c))
        yield "cols-1", np.zeros((r, max(c - 1, 0)))
        yield "cols+1", np.zeros((r, c + 1))
        yield "1d", np.zeros(r * c)
    for v in (math.nan, math.inf, -math.inf, 1e308, -1e308):
        yield f"all {v}", np.full(a.shape, v)
    if a.size:
        one = a.astype(float).copy()
        one.flat[0] = math.nan
        yield "one nan", one
    yield "int", np.zeros(a.shape, dtype=np.int64)
    yield "complex", np.zeros(a.shape, dtype=complex)
    yield "None", None


def variants(value: Any, depth: int = 0) -> Iterator[tuple[str, Any]]:
    """(label, bad value) for ``value``: its type's bad values and, nested, its parts'."""
    if isinstance(value, bool):
        yield "None", None
        yield "str", "yes"
    elif isinstance(value, int):
        for v in BAD_INTS:
            yield str(v), v
        yield "nan", math.nan
        yield "None", None
    elif isinstance(value, float):
        for v in BAD_FLOATS:
            yield repr(v), v
        yield "None", None
        yield "str", "1.0"
    elif isinstance(value, str):
        for v in ("", "bogus", "é" * 2000):
            yield repr(v[:8]), v
        yield "None", None
    elif isinstance(value, np.ndarray):
        yield from _arrays(value)
    elif isinstance(value, dict):
        yield "{}", {}
        yield "None", None
        if depth >= NESTING:
            return
        for key in list(value):
            cut = dict(value)
            del cut[key]
            yield f"-{key}", cut
            for label, bad in variants(value[key], depth + 1):
                changed = dict(value)
                changed[key] = bad
                yield f"{key}={label}", changed
        yield "+bogus", {**value, "bogus_key": 1.0}
    elif isinstance(value, (list, tuple)):
        kind = type(value)
        yield "empty", kind()
        yield "None", None
        if value:
            yield "short", kind(value[:-1])
            yield "long", kind(list(value) + [value[-1]])
            yield "x50", kind(list(value) * 50)
            if depth < NESTING:
                for i in {0, len(value) - 1}:
                    for label, bad in variants(value[i], depth + 1):
                        changed = list(value)
                        changed[i] = bad
                        yield f"[{i}]={label}", kind(changed)
    elif value is None:
        yield "nan", math.nan
        yield "empty", np.zeros(0)
    else:
        yield "None", None
        yield "int", 3


def _digest(result: Any) -> str:
    h = hashlib.sha1()

    def feed(v: Any) -> None:
        if isinstance(v, np.ndarray):
            h.update(repr((v.dtype.str, v.shape)).encode())
            h.update(np.ascontiguousarray(v).tobytes())
        elif isinstance(v, dict):
            for k in sorted(v, key=str):
                h.update(str(k).encode())
                feed(v[k])
        elif isinstance(v, (list, tuple)):
            for x in v:
                feed(x)
        elif isinstance(v, float):
            h.update(np.float64(v).tobytes())
        elif isinstance(v, (int, str, bool)) or v is None:
            h.update(repr(v).encode())
        elif hasattr(v, "as_dict"):
            feed(v.as_dict())
        else:
            h.update(type(v).__name__.encode())
    feed(result)
    return h.hexdigest()[:16]


class Fuzz:
    """Counts and prints the outcome of every call."""

    def __init__(self) -> None:
        self.calls = 0
        self.refused = 0

    def call(self, name: str, fn: Callable[..., Any], *args: Any, digest: bool = True) -> Any:
        _out.write(f"call {name}\n")
        _out.flush()
        self.calls += 1
        try:
            result = fn(*args)
        except Exception as e:  # noqa: BLE001 - a refusal is what we want; only a crash is bad
            self.refused += 1
            _out.write(f"  raised {type(e).__name__}\n")
            return None
        _out.write(f"  returned {_digest(result) if digest else '-'}\n")
        return result

    def each(self, name: str, fn: Callable[..., Any], *args: Any, digest: bool = True,
             keep: tuple[int, ...] = ()) -> None:
        """``fn(*args)``, then with every bad variant of each argument but those in ``keep``."""
        self.call(f"{name} good", fn, *args, digest=digest)
        for i, arg in enumerate(args):
            if i in keep:
                continue
            for label, bad in variants(arg):
                changed = list(args)
                changed[i] = bad
                self.call(f"{name} arg{i} {label}", fn, *changed, digest=digest)


# ------------------------------------------------------------------------- the good arguments
def _setup(config: str | None) -> dict:
    from pathlib import Path

    from elregion.controllers.afrbc import afrbc_setup
    from elregion.controllers.base import reference_tuple
    from elregion.core import arm, arm_model, load_core, params_dict
    from elregion.scenario.config import load_scenario
    from elregion.simulation.build import build

    path = None if config is None else Path(__file__).resolve().parents[1] / "configs" / \
        f"{config}.yaml"
    sc, _ = load_scenario(path, None)
    setup = build(sc, "test")
    robot, ctrl = setup.robot, setup.controller
    q = np.asarray(setup.q0, dtype=float)
    dq = np.asarray(setup.dq0, dtype=float) + 0.1
    law_setup = afrbc_setup(robot, ctrl.regions, ctrl.task_regions, ctrl.rp, ctrl.tp, ctrl.p,
                            ctrl.torque_limit, ctrl.q_range)
    return {"core": load_core(), "setup": setup, "robot": robot, "ctrl": ctrl, "q": q, "dq": dq,
            "model": arm_model(robot), "arm": arm(robot), "law_setup": law_setup,
            "ref": reference_tuple(ctrl.reference(0.0)), "params": params_dict,
            "sc": sc, "safety": ctrl.safety_spec()}


def group_arm(f: Fuzz, e: dict) -> None:
    core, q, dq, a = e["core"], e["q"], e["dq"], e["arm"]
    from elregion.core import arm_model_spec

    spec = arm_model_spec(e["robot"])
    f.each("ArmModel.from_spec", core.ArmModel.from_spec, spec)
    f.call("ArmModel truncated", core.ArmModel.from_spec,
           {**spec, "model": spec["model"][: len(spec["model"]) // 2]})
    f.call("Arm None", core.Arm, None)
    f.each("terms", a.terms, q, dq)
    f.each("jacobian", a.jacobian, q)
    f.each("mass_matrix", a.mass_matrix, q)
    f.each("gravity", a.gravity, q)
    f.each("forward_dynamics", a.forward_dynamics, q, dq, np.ones_like(q))
    f.each("task_error", a.task_error, q, np.array([0.3, 0.2, 0.0]), np.eye(3))
    f.each("jacobian_and_hessian", a.jacobian_and_hessian, q)
    for kind in ("det", "sigma_min", "manipulability", "condition"):
        f.each(f"measure {kind}", a.measure, kind, q)
        f.each(f"measure_and_gradient {kind}", a.measure_and_gradient, kind, q)
    f.each("time_pinocchio", a.time_pinocchio, q, dq, 3, digest=False, keep=(2,))
    for repeats in (-1, 0, 2**31 - 1, 2**62):
        f.call(f"time_pinocchio repeats={repeats}", a.time_pinocchio, q, dq, repeats,
               digest=False)
    t = np.zeros((4, len(q)))
    f.each("reference", a.reference, t + q, t, t)


def group_law(f: Fuzz, e: dict) -> None:
    core, q, dq, ref = e["core"], e["q"], e["dq"], e["ref"]
    law = core.AFRBCLaw(e["model"], e["law_setup"])
    f.each("AFRBCLaw", core.AFRBCLaw, e["model"], e["law_setup"])
    state = law.initial_state()
    out = f.call("compute good", law.compute, 0.0, q, dq, ref, state)
    f.each("compute", law.compute, 0.0, q, dq, ref, state)
    update = out[3]
    f.each("advance", law.advance, state, update, 1e-3)
    side = np.asarray(state.side)
    filt = np.zeros(len(state.coefficients))
    f.each("pushes", law.pushes, q, dq, 1e-3, filt, side, q)
    for i in (-1, 0, 1, 1000, 2**31):
        f.call(f"region_rho {i}", law.region_rho, i, q)
        f.call(f"region_distance {i}", law.region_distance, i, q)
    f.each("region_rho", law.region_rho, 0, q, keep=(0,))
    f.each("basis", law.basis, q, dq)
    theta = np.asarray(state.theta)
    xi = np.asarray(law.basis(q, dq))
    z2 = np.ones(len(q))
    f.each("adaptation_rate", law.adaptation_rate, theta, xi, z2)
    f.each("integrate", law.integrate, theta, theta + 1.0, 1e-3)
    m = e["robot"].task.dim
    kx = np.ones(len(state.k_x))
    f.each("task_pull", law.task_pull, np.zeros(m), np.zeros(m), 10.0, kx)
    f.each("task_region_gains", law.task_region_gains, np.zeros(m), np.zeros(m), 1e-3, kx)
    fields = state.as_dict()
    for key, value in fields.items():
        for label, bad in variants(value):
            f.call(f"replace {key}={label}", lambda k=key, b=bad: state.replace(**{k: b}))
    f.call("replace unknown", lambda: state.replace(bogus=1.0))
    nan_state = state.replace(q_hat=np.full(len(q), math.nan))
    f.call("compute nan state", law.compute, 0.0, q, dq, ref, nan_state)


def group_controllers(f: Fuzz, e: dict) -> None:
    core, q, dq, ref, model, sc = e["core"], e["q"], e["dq"], e["ref"], e["model"], e["sc"]
    limit = np.asarray(e["ctrl"].torque_limit, dtype=float).tolist()
    params = e["params"]
    specs = {"afrbc": {"kind": "afrbc", "setup": e["law_setup"]},
             "dls": {"kind": "dls", "params": params(sc.dls), "torque_limit": limit},
             "pinv": {"kind": "pinv", "params": params(sc.dls), "torque_limit": limit},
             "transpose": {"kind": "transpose", "params": params(sc.transpose),
                           "torque_limit": limit},
             "servo": {"kind": "servo", "params": params(sc.servo),
                       "velocity_limit": [1.0] * len(q), "torque_limit": limit}}
    built = []
    for name, spec in specs.items():
        if name != "afrbc":  # AFRBC's setup is fuzzed in the law group
            f.each(f"make_law {name}", core.make_law, model, spec, keep=(0,))
        built.append((name, core.make_law(model, spec)))
    f.call("make_law no model", core.make_law, None, specs["dls"])
    for name, c in built:
        f.each(f"{name} evaluate", c.evaluate, 0.0, q, dq, ref)
        f.each(f"{name} time_compute", c.time_compute, 0.0, q, dq, ref, 2, digest=False,
               keep=(4,))
        for repeats in (-1, 0, 2**31 - 1):
            f.call(f"{name} time_compute {repeats}", c.time_compute, 0.0, q, dq, ref, repeats,
                   digest=False)
        f.call(f"{name} fresh", c.fresh)
        stepper = core.Controller(c, model, e["safety"])
        f.each(f"{name} step_with", stepper.step_with, 0.0, q, dq, ref)
        f.call(f"{name} step no trajectory", stepper.step, 0.0, q, dq)
        stepper.set_trajectory(core.SinusoidTrajectory(q, np.full_like(q, 0.1),
                                                       np.ones_like(q), np.zeros_like(q)))
        f.each(f"{name} step", stepper.step, 0.0, q, dq)
        f.call(f"{name} reset", stepper.reset)
        f.call(f"{name} tau_raw", lambda s=stepper: s.tau_raw)
        f.call(f"{name} log", lambda s=stepper: s.log)
        for label, t in (("missed", 1.0), ("missed nan", math.nan), ("missed back", -1.0)):
            f.call(f"{name} {label}", stepper.missed, t)
        f.call(f"{name} mode", lambda s=stepper: (s.mode, s.fault))
        f.call(f"{name} resume", stepper.resume)
        f.call(f"{name} step after resume", stepper.step, 2.0, q, dq)
        f.call(f"{name} set_trajectory None", stepper.set_trajectory, None)
        f.call(f"{name} step after None", stepper.step, 0.0, q, dq)
    f.each("Controller", core.Controller, built[0][1], model, e["safety"])
    f.each("SinusoidTrajectory", core.SinusoidTrajectory, q, np.ones_like(q), np.ones_like(q),
           np.zeros_like(q))
    f.call("singularity_scale good", core.singularity_scale, 0.5, True, 0.1, 0.01, 2.0)
    f.each("singularity_scale", core.singularity_scale, 0.5, True, 0.1, 0.01, 2.0)


class _Adapter:
    """A controller written in Python that answers with whatever it was told to."""

    def __init__(self, n: int, answer: Callable[[], Any]) -> None:
        self.n, self.answer = n, answer

    def fresh(self) -> _Adapter:
        return self

    def reset(self) -> None:
        pass

    def compute(self, *args: Any) -> Any:
        return self.answer()

    def advance(self, dt: float) -> None:
        pass


def _spec(e: dict, steps: int = 20) -> Any:
    core, setup, robot = e["core"], e["setup"], e["robot"]
    from elregion.plants import make_plant
    from elregion.trajectories import sample_reference

    sc, n = setup.scenario, robot.n
    t = np.arange(steps + 1) * sc.dt
    ref = sample_reference(robot, setup.trajectory, t)
    plant = make_plant(robot, sc.plant, dt=sc.dt, torque_limit=setup.torque_limit)
    spec = core.LoopSpec()
    spec.steps, spec.delay = steps, 0
    spec.q0, spec.dq0 = setup.q0, setup.dq0
    spec.torque_limit = setup.torque_limit
    spec.plant = plant.plant_spec()
    spec.noise_q = spec.noise_dq = np.zeros((0, n))
    spec.q_d, spec.dq_d, spec.ddq_d = ref.q_d, ref.dq_d, ref.ddq_d
    spec.p_d, spec.R_d = ref.p_d, ref.R_d.reshape(len(t), 9)
    spec.x_d, spec.dx_d, spec.ddx_d = ref.x_d, ref.dx_d, ref.ddx_d
    spec.measure = "sigma_min"
    spec.divergence_speed = 100.0
    return spec, plant


_SPEC_FIELDS = ("steps", "first", "delay", "q0", "dq0", "torque_limit", "noise_q", "noise_dq",
                "q_d", "dq_d", "ddq_d", "p_d", "R_d", "x_d", "dx_d", "ddx_d", "measure",
                "divergence_speed")
_PLANT_FIELDS = ("dt", "substeps", "lower", "upper", "joint_limits", "tau_ext", "has_window",
                 "window_start", "window_end", "runaway")


_ARRAYS = ("noise_q", "noise_dq", "q_d", "dq_d", "ddq_d", "p_d", "R_d", "x_d", "dx_d", "ddx_d")


def _loop_chunks(f: Fuzz, e: dict, law: Any, engine: Any, arm: Any) -> None:
    """core.Loop: chunks out of order, empty, past the end, after the end, and bad fields."""
    core = e["core"]

    def chunks(*parts: tuple[int, int], field: str | None = None, bad: Any = None) -> Any:
        whole, _ = _spec(e)
        loop = core.Loop(law.controller(), engine, arm, whole)
        out = None
        for first, rows in parts:
            s, _ = _spec(e)
            for name in _ARRAYS:
                values = getattr(whole, name)
                setattr(s, name, values[max(first, 0):max(first, 0) + rows] if len(values)
                        else values)
            s.first = first
            if field is not None:
                setattr(s, field, bad)
            out = loop.run(s)
        return out

    f.call("Loop whole", chunks, (0, 21))
    f.call("Loop two chunks", chunks, (0, 7), (7, 14))
    for label, parts in [("gap", ((0, 7), (9, 12))), ("again", ((0, 7), (0, 7))),
                         ("first -1", ((-1, 5),)), ("no rows", ((0, 0),)),
                         ("past the end", ((0, 7), (7, 30))),
                         ("after the end", ((0, 21), (21, 1)))]:
        f.call(f"Loop {label}", chunks, *parts)
    for name in ("steps", "delay", "torque_limit", "first"):
        for label, bad in variants(getattr(_spec(e)[0], name)):
            f.call(f"Loop second chunk {name}={label}",
                   lambda k=name, b=bad: chunks((0, 7), (7, 14), field=k, bad=b))
    f.each("Loop", core.Loop, law.controller(), engine, arm, _spec(e)[0], None, keep=(4,))


def group_loop(f: Fuzz, e: dict) -> None:
    core, arm, model = e["core"], e["arm"], e["model"]
    n = e["robot"].n
    law = core.AFRBCLaw(model, e["law_setup"])
    spec, plant = _spec(e)
    engine = plant.core_engine()
    f.call("run good", core.run, law.controller(), engine, arm, spec, None)
    for name in _SPEC_FIELDS:
        good = getattr(spec, name)
        for label, bad in variants(good):
            fresh, _ = _spec(e)

            def setter_then_run(s=fresh, k=name, b=bad):
                setattr(s, k, b)
                return core.run(law.controller(), engine, arm, s, None)
            f.call(f"run {name}={label}", setter_then_run)
    for name in _PLANT_FIELDS:
        good = getattr(spec.plant, name)
        for label, bad in variants(good):
            fresh, _ = _spec(e)

            def plant_then_run(s=fresh, k=name, b=bad):
                p = s.plant
                setattr(p, k, b)
                s.plant = p
                return core.run(law.controller(), engine, arm, s, None)
            f.call(f"run plant.{name}={label}", plant_then_run)
    _loop_chunks(f, e, law, engine, arm)
    f.call("run progress raises", core.run, law.controller(), engine, arm, _spec(e, 3000)[0],
           lambda k, total: 1 / 0)
    f.call("run progress not callable", core.run, law.controller(), engine, arm,
           _spec(e, 3000)[0], 42)
    for label, answer in [
            ("None", lambda: None), ("short", lambda: (np.zeros(n - 1), np.zeros(n), np.zeros(0))),
            ("nan", lambda: (np.full(n, math.nan), np.zeros(n), np.zeros(0))),
            ("raises", lambda: 1 / 0), ("tuple of 1", lambda: (np.zeros(n),)),
            ("strings", lambda: ("a", "b", "c")),
            ("wrong log", lambda: (np.zeros(n), np.zeros(n), np.zeros(1000)))]:
        py = core.PythonLaw(_Adapter(n, answer), [], n, e["robot"].task.dim)
        f.call(f"PythonLaw {label}", core.run, py, engine, arm, spec, None)
    f.each("PythonLaw", core.PythonLaw, _Adapter(n, lambda: None), [], n, 2,
           keep=(0,))
    f.call("PythonLaw channels bad", core.PythonLaw, _Adapter(n, lambda: None),
           [("a", (2**31, 2**31))], n, 2)
    f.call("PythonLaw channels garbage", core.PythonLaw,
           _Adapter(n, lambda: None), ["x", 3], n, 2)

    class BadPlant:
        def __init__(self, answer):
            self.answer = answer

        def substep(self, q, v, held, h):
            return self.answer()

        def acceleration(self, q, v, tau):
            return self.answer()

        def mass_matrix(self, q):
            return self.answer()

    for label, answer in [("None", lambda: None), ("short", lambda: (np.zeros(1), np.zeros(1))),
                          ("nan", lambda: (np.full(n, math.nan), np.full(n, math.nan))),
                          ("raises", lambda: 1 / 0)]:
        eng = core.PythonEngine(BadPlant(answer), n)
        f.call(f"PythonEngine {label}", core.run, law.controller(), eng, arm, spec, None)
    for nv in (-1, 0, n + 1, 2**31):
        f.call(f"PythonEngine nv={nv}", core.PythonEngine, BadPlant(lambda: None), nv)
    pe = core.PinocchioEngine(model, np.zeros(n), np.zeros(n), 0.1)
    f.each("PinocchioEngine", core.PinocchioEngine, model, np.zeros(n), np.zeros(n), 0.1)
    q, dq = e["q"], e["dq"]
    f.each("engine acceleration", pe.acceleration, q, dq, np.zeros(n))
    f.each("engine substep", pe.substep, q, dq, np.zeros(n), 1e-4)
    f.each("engine mass_matrix", pe.mass_matrix, q)
    f.each("joint_stop", core.joint_stop, pe, spec.plant, q, dq)
    f.each("plant_period", core.plant_period, pe, spec.plant, 0.0, q, dq, np.zeros(n))


def group_pieces(f: Fuzz, e: dict) -> None:
    law = e["core"].law
    n = e["robot"].n
    setup = e["law_setup"]
    for key in ("kp_system", "kx_system", "table_i", "table_ii", "tuner_external"):
        f.each(f"RuleBase2 {key}", law.RuleBase2, setup[key])
    q_range = np.array([[-1.0, 1.0]] * n)
    f.each("JointBasis.make", law.JointBasis.make, q_range, 5, 0.4, True, [-1.0, 1.0], 0.5)
    f.each("FullBasis.make", law.FullBasis.make, q_range, 3, 0.4, True, [-1.0, 1.0])
    for sets in (10**6, 2**31 - 1):
        f.call(f"FullBasis.make sets={sets}", law.FullBasis.make, q_range, sets, 0.4, True,
               [-1.0, 1.0])
    f.each("lowpass", law.lowpass, 0.0, 1.0, 1e-3, 0.01)
    regions = setup["task_regions"] or setup["push_regions"]
    _generic(f, law, regions[0] if regions else {})


def _generic(f: Fuzz, law: Any, region: dict) -> None:
    """Every free function of ``_core.law`` with arguments built from its signature."""
    import re

    n = 2
    for name in ("measurement_filter", "region_push", "resolved_rate", "switching",
                 "tracking_potential", "virtual_control", "within_limits", "without_inward",
                 "fit_budget", "internal_task_potential"):
        fn = getattr(law, name)
        sig = (fn.__doc__ or "").split("\n")[0]
        params = re.findall(r"(\w+): ([^,()\]]+(?:\[[^\]]*\])?)", sig[sig.index("("):])
        args = []
        for _name, ptype in params:
            if "shape=(*, *)" in ptype:
                args.append(np.eye(n))
            elif "ndarray" in ptype:
                args.append(np.ones(n))
            elif ptype.startswith("float"):
                args.append(0.5)
            elif ptype.startswith("int"):
                args.append(4)
            elif ptype.startswith("bool"):
                args.append(True)
            elif ptype.startswith("str"):
                args.append("dls" if name == "virtual_control" else "x")
            elif ptype.startswith("dict"):
                args.append(region)
            else:
                args.append(None)
        f.each(name, fn, *args)


def group_file(f: Fuzz, e: dict) -> None:
    """Exported controller files: every key of the file mutated, then text that is not JSON."""
    import json
    import tempfile
    from pathlib import Path

    from elregion.deploy import controller_file

    core = e["core"]
    data = controller_file(e["setup"], simulation=False)
    sim = controller_file(e["setup"], simulation=True)["simulation"]
    sim = {**sim, "steps": 20, "noise_q": [], "noise_dq": []}
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "ctrl.json"

        def read(doc: Any, text: str | None = None) -> Any:
            path.write_text(json.dumps(doc) if text is None else text, encoding="utf-8")
            return core.read_controller_file(str(path))

        def run(doc: Any) -> Any:
            path.write_text(json.dumps(doc), encoding="utf-8")
            return core.simulate_file(str(path))

        f.each("read_controller_file", read, data)

        def from_file(doc: Any) -> Any:
            path.write_text(json.dumps(doc), encoding="utf-8")
            c = core.Controller.from_file(str(path))
            return c.step(0.0, e["q"], e["dq"])

        f.each("Controller.from_file", from_file, data)
        f.each("simulate_file", run, {**data, "simulation": sim})
        for label, text in [("empty", ""), ("not json", "{format: 1"), ("array", "[1, 2]"),
                            ("deep", "[" * 100000 + "]" * 100000), ("nul", "\x00" * 10),
                            ("huge number", '{"format": "elregion-controller", "version": '
                                            '1e999999}')]:
            f.call(f"read_controller_file {label}", read, None, text)
        f.call("read_controller_file missing", core.read_controller_file, folder + "/none.json")
        f.call("read_controller_file folder", core.read_controller_file, folder)


def group_paths(f: Fuzz, e: dict) -> None:
    """The task paths' IK and Hermite trajectories, and streamed targets."""
    core, model, q, dq = e["core"], e["model"], e["q"], e["dq"]
    robot = e["robot"]
    m = robot.task.dim
    from elregion.trajectories import IKSettings

    settings = IKSettings().core_params()
    lower, upper = np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float)
    f.each("TaskIK", core.TaskIK, model, lower, upper, settings, keep=(0,))
    ik = core.TaskIK(model, lower, upper, settings)
    k = 5
    t = np.arange(k) * 1e-3
    p = np.tile(np.array([0.3, 0.0, 0.2]), (k, 1))
    R = np.tile(np.eye(3).ravel(), (k, 1))
    zeros = np.zeros((k, m))
    f.each("solve_path", ik.solve_path, t, p, R, zeros, zeros, q)
    knots = np.linspace(0.0, 1.0, 4)
    Q = np.tile(q, (4, 1))
    f.each("HermiteTrajectory", core.HermiteTrajectory, knots, Q, Q * 0, Q * 0)
    h = core.HermiteTrajectory(knots, Q, Q * 0, Q * 0)
    f.each("Hermite sample", h.sample, np.linspace(-1, 2, 7))
    f.each("Hermite call", h, 0.5)
    ctrl = core.Controller(e["ctrl"].core_law(), model, e["safety"])
    ctrl.set_ik(ik)
    x = np.zeros(m)
    if robot.task.kind == "pose":
        f.each("step_pose", ctrl.step_pose, 0.0, q, dq, np.array([0.3, 0.0, 0.2]), np.eye(3),
               np.zeros(6), np.zeros(6))
    else:
        f.each("step_position", ctrl.step_position, 0.0, q, dq, x, np.zeros(m), np.zeros(m))


GROUPS = {"arm": group_arm, "law": group_law, "controllers": group_controllers,
          "loop": group_loop, "pieces": group_pieces, "file": group_file,
          "paths": group_paths}


def main(argv: list[str]) -> int:
    import faulthandler

    faulthandler.enable()
    np.seterr(all="ignore")
    config = None
    if argv and argv[0].startswith("--config="):
        config, argv = argv[0].split("=", 1)[1], argv[1:]
    names = argv or list(GROUPS)
    e = _setup(config)
    _out.write(f"robot {e['robot'].name}, {e['robot'].n} joints\n")
    f = Fuzz()
    for name in names:
        GROUPS[name](f, e)
    _out.write(f"done {f.calls} calls, {f.refused} refused\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
