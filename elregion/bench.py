"""``elregion bench``: what one control step costs, next to what Pinocchio alone costs.

For each case (the exoskeleton's ``default`` preset, UR5 ``elbow_pose``, Panda ``reach``) and
controller (default afrbc, region, dls; ``--controllers`` takes any registered one), in one
process:

* ``path`` — ``python`` (the reference) or ``compiled``: a controller the compiled core
  implements (:mod:`elregion.core`: afrbc, region, dls, pinv, transpose, servo) gets a row on
  each path, its step timed inside C++ and its run on the compiled closed loop;
* ``step_us`` — median time of one control step (``Controller.compute``, or the core's
  ``compute``) over the states of a closed-loop run, after a warm-up; ``step_us_p10``/``p90``
  give the spread;
* ``pinocchio_us`` — median time of the Pinocchio calls such a step needs, done alone: the
  frame Jacobian and its time derivative (``computeJointJacobiansTimeVariation``,
  ``updateFramePlacement``, ``getFrameJacobian``, ``getFrameJacobianTimeVariation``) and the
  terms M, C, G (``crba``, ``computeCoriolisMatrix``, ``computeGeneralizedGravity``); called
  from Python on the ``python`` path, from C++ (the core's own Pinocchio) on ``compiled``;
* ``ratio`` = step_us / pinocchio_us: how much the law (and on the Python path, Python) adds;
* ``realtime_factor`` — simulated seconds per wall second of a closed-loop run with full
  logging (default 20 s);
* ``fuzzy`` — the time of one scalar evaluation of each fuzzy system;
* ``plant`` — per robot, the plant's integrator step (RK4 on ABA with friction) on the Python
  path (``python_us``) and in the compiled core (``compiled_us``, :mod:`elregion.core`);
* ``discovery`` — per robot, one search of its singular sets (``search_s``) and a read of the
  same result from the disk cache (``cached_s``, :mod:`elregion.discovery_cache`);
* ``threads`` — four closed-loop runs of the first case one after the other and in four threads
  (the compiled loop releases the GIL).

Timings are wall-clock medians on whatever else the machine is doing; run it on a quiet
machine and compare medians, not single calls.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import platform
import statistics
import sys
import time
from typing import Any

import numpy as np
import pinocchio as pin

from elregion.assembly import build
from elregion.config import load_scenario
from elregion.parsing import number, whole_number
from elregion.resources import bundled_configs
from elregion.sim import simulate
from elregion.trajectories import sample_reference

__all__ = ["CASES", "add_parser", "bench_case", "cmd_bench"]

CASES = (("exo2dof", "exo2dof", "default"), ("ur5", "ur5", "elbow_pose"),
         ("panda", "panda", "reach"))
CONTROLLERS = ("afrbc", "region", "dls")


def _percentile(values: list[float], p: float) -> float:
    return float(np.percentile(np.asarray(values), p))


def _time_calls(fn, args_list, warmup: int = 200) -> list[float]:
    """Time fn(*args) once per args tuple [µs], after ``warmup`` untimed calls."""
    for a in args_list[:warmup]:
        fn(*a)
    clock = time.perf_counter_ns
    out = []
    for a in args_list:
        t0 = clock()
        fn(*a)
        out.append((clock() - t0) * 1e-3)
    return out


@contextlib.contextmanager
def _core_path(path: str):
    """``ELREGION_CORE`` set to ``path`` for the block (then as it was)."""
    from elregion.core import CORE_ENV

    old = os.environ.get(CORE_ENV)
    os.environ[CORE_ENV] = path
    try:
        yield
    finally:
        if old is None:
            del os.environ[CORE_ENV]
        else:
            os.environ[CORE_ENV] = old


def bench_case(config: str, preset: str, controller: str, *, steps: int = 3000,
               duration: float = 20.0, path: str = "python") -> dict | None:
    """Measure one case on one path (see the module docstring); returns its row of the JSON.

    ``path`` is ``python`` (the reference) or ``compiled`` (the core's controller and closed
    loop; None when this controller has no compiled counterpart or the core is missing).
    """
    with _core_path(path):
        return _bench_case(config, preset, controller, steps=steps, duration=duration,
                           path=path)


def _bench_case(config: str, preset: str, controller: str, *, steps: int, duration: float,
                path: str) -> dict | None:
    base, _ = load_scenario(bundled_configs()[config], preset)
    # States of a short closed-loop run: what the step sees in use.
    short = dataclasses.replace(base, controller=controller,
                                duration=max(steps * base.dt, 10 * base.dt))
    setup = build(short, preset)
    compiled = setup.controller.compiled() if path == "compiled" else None
    if path == "compiled" and compiled is None:
        return None
    run = simulate(setup)
    k = min(steps, len(run.t))
    ref = sample_reference(setup.robot, setup.trajectory, run.t[:k])
    refs = [ref.at(i) for i in range(k)]
    ctrl = setup.controller
    # The states the controller had along the run (its measurements replayed without noise).
    states, state = [], ctrl.initial_state()
    for i in range(k):
        states.append(state)
        state = ctrl.advance(state, ctrl.compute(float(run.t[i]), run.q[i], run.dq[i], state,
                                                 refs[i]), setup.scenario.dt)
    args = [(float(run.t[i]), run.q[i].copy(), run.dq[i].copy(), states[i], refs[i])
            for i in range(k)]
    if compiled is None:
        step = _time_calls(ctrl.compute, args)
    else:  # timed inside C++: the call from Python is not part of a compiled step
        fast = compiled[0]

        def one(t: float, q: np.ndarray, dq: np.ndarray, state: Any, r: Any) -> float:
            return fast.time_compute(t, q, dq, r.q_d, r.dq_d, r.ddq_d, r.p_d, r.R_d, r.dx_d,
                                     r.ddx_d, 1) * 1e6

        for a in args[:200]:
            one(*a)
        step = [one(*a) for a in args]

    model, data, fid = setup.model.model, setup.model.data, setup.model.frame_id
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def pinocchio_calls(q: np.ndarray, dq: np.ndarray) -> None:
        pin.computeJointJacobiansTimeVariation(model, data, q, dq)
        pin.updateFramePlacement(model, data, fid)
        pin.getFrameJacobian(model, data, fid, lwa)
        pin.getFrameJacobianTimeVariation(model, data, fid, lwa)
        pin.crba(model, data, q)
        pin.computeCoriolisMatrix(model, data, q, dq)
        pin.computeGeneralizedGravity(model, data, q)

    if compiled is None:
        pino = _time_calls(pinocchio_calls, [(a[1], a[2]) for a in args])
    else:  # the same calls made from C++, the floor of a compiled step
        from elregion.core import arm_core

        arm = arm_core(setup.model)
        assert arm is not None  # the controller's core was built from it
        for a in args[:200]:
            arm.time_pinocchio(a[1], a[2], 1)
        pino = [arm.time_pinocchio(a[1], a[2], 1) * 1e6 for a in args]

    full = dataclasses.replace(base, controller=controller, duration=duration)
    full_setup = build(full, preset)
    start = time.perf_counter()
    result = simulate(full_setup)
    wall = time.perf_counter() - start
    step_us = statistics.median(step)
    pin_us = statistics.median(pino)
    return {
        "robot": setup.robot.name,
        "n": setup.robot.n,
        "controller": controller,
        "path": path,
        "preset": preset,
        "step_us": round(step_us, 2),
        "step_us_p10": round(_percentile(step, 10), 2),
        "step_us_p90": round(_percentile(step, 90), 2),
        "pinocchio_us": round(pin_us, 2),
        "pinocchio_us_p10": round(_percentile(pino, 10), 2),
        "pinocchio_us_p90": round(_percentile(pino, 90), 2),
        "ratio": round(step_us / pin_us, 2),
        "realtime_factor": round(float(result.t[-1]) / wall, 2),
        "run_wall_s": round(wall, 2),
        "samples": k,
    }


def bench_fuzzy(repeats: int = 20000) -> list[dict]:
    """Time one scalar evaluation of each fuzzy system [µs] (medians of batches)."""
    from elregion.fuzzy import (
        FuzzyBasis,
        JointGaussianBasis,
        RegionTuner,
        kp_system,
        table_i_system,
        table_ii_system,
    )

    tuner = RegionTuner("external")
    basis = FuzzyBasis([(-1.0, 1.0, 6), (-1.0, 1.0, 6)])
    joint_basis = JointGaussianBasis(np.array([[-1.0, 1.0], [-1.0, 1.0]]), 6)
    x2 = np.array([0.3, -0.2])
    cases = {
        "table_i_system(q2, dq2)": lambda: table_i_system(0.4, -0.3),
        "table_ii_system(q2, dq2)": lambda: table_ii_system(2.9, 0.2),
        "kp_system(e, de)": lambda: kp_system(0.004, -0.001),
        "RegionTuner(rho, approach)": lambda: tuner(0.4, 0.3),
        "FuzzyBasis, 36 rules": lambda: basis(x2),
        "JointGaussianBasis, 2 joints x 6 sets": lambda: joint_basis(x2),
    }
    rows = []
    for name, fn in cases.items():
        batches = []
        for _ in range(7):
            t0 = time.perf_counter()
            for _ in range(repeats // 7):
                fn()
            batches.append((time.perf_counter() - t0) / (repeats // 7) * 1e6)
        rows.append({"system": name, "us": round(statistics.median(batches), 2)})
    return rows


def bench_plant(config: str, preset: str, steps: int = 3000) -> dict:
    """Median µs of one plant integrator step (RK4 on ABA with friction), Python and compiled.

    On the states of a short closed-loop run of the case; ``compiled_us`` is None when the
    compiled core is not built or cannot take the robot (:mod:`elregion.core`).
    """
    from elregion.plants.base import rk4
    from elregion.plants.pinocchio_plant import PinocchioPlant

    scenario, _ = load_scenario(bundled_configs()[config], preset)
    scenario = dataclasses.replace(scenario, duration=min(scenario.duration, 1.0))
    setup = build(scenario, preset)
    result = simulate(setup)
    plant = setup.plant
    assert isinstance(plant, PinocchioPlant)  # the bundled cases' engine
    held = [(q, v, tau) for q, v, tau in zip(result.q, result.dq, result.tau)][:steps]
    python = _time_calls(lambda q, v, tau: rk4(plant._accel, q, v, tau, plant.h), held)
    compiled = None
    fast = plant.core  # the compiled step the run itself used (None: the Python path)
    if fast is not None:
        compiled = statistics.median(
            _time_calls(lambda q, v, tau: fast.rk4(q, v, tau, plant.h), held))
    return {"robot": config, "n": setup.robot.n, "python_us": statistics.median(python),
            "compiled_us": compiled}


def bench_threads(config: str, preset: str, runs: int = 4, duration: float = 20.0) -> dict:
    """Seconds of ``runs`` closed-loop runs one after the other, and in as many threads.

    The compiled loop releases the GIL, so threads run side by side (on the Python path they
    take turns). Each run has its own setup; every setup has run once before the timing.
    """
    from concurrent.futures import ThreadPoolExecutor

    scenario, _ = load_scenario(bundled_configs()[config], preset)
    scenario = dataclasses.replace(scenario, duration=duration)
    setups = [build(scenario, preset) for _ in range(runs)]
    for s in setups:
        simulate(s)
    start = time.perf_counter()
    for s in setups:
        simulate(s)
    sequential = time.perf_counter() - start
    with ThreadPoolExecutor(runs) as pool:
        start = time.perf_counter()
        list(pool.map(simulate, setups))
        threaded = time.perf_counter() - start
    return {"robot": config, "runs": runs, "duration_s": duration, "sequential_s": sequential,
            "threads_s": threaded}


def bench_discovery(config: str, preset: str) -> dict:
    """Seconds of one search of the case's singular sets, and of a read from the disk cache.

    The cached read goes to a temporary cache directory, so the user's cache is untouched.
    """
    import tempfile

    from elregion import discovery_cache
    from elregion.assembly import discover, load_robot

    scenario, _ = load_scenario(bundled_configs()[config], preset)
    robot = load_robot(scenario)
    start = time.perf_counter()
    report = discover(robot, scenario, disk=False)
    search = time.perf_counter() - start
    saved = {k: os.environ.get(k) for k in ("ELREGION_CACHE", "ELREGION_CACHE_DIR")}
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["ELREGION_CACHE"], os.environ["ELREGION_CACHE_DIR"] = "on", tmp
        try:
            sp = scenario.singularities
            discovery_cache.store_report(
                discovery_cache.report_key(robot, sp.measure, sp.samples, sp.seed), report)
            reads = _time_calls(lambda: discover(robot, scenario), [()] * 20, warmup=2)
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
    return {"robot": config, "search_s": search, "cached_s": statistics.median(reads) * 1e-6}


def machine() -> dict:
    """What the numbers were measured on."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "pinocchio": pin.__version__}


def _table(rows: list[dict]) -> str:
    head = ("robot", "n", "controller", "path", "step µs (p10–p90)", "pinocchio µs", "ratio",
            "RTF")
    lines = [head]
    for r in rows:
        lines.append((r["robot"], str(r["n"]), r["controller"], r["path"],
                      f"{r['step_us']:.1f} ({r['step_us_p10']:.1f}–{r['step_us_p90']:.1f})",
                      f"{r['pinocchio_us']:.1f}", f"{r['ratio']:.1f}",
                      f"{r['realtime_factor']:.1f}"))
    widths = [max(len(x[i]) for x in lines) for i in range(len(head))]
    out = ["  ".join(c.ljust(w) for c, w in zip(line, widths)) for line in lines]
    out.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(out)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """The ``bench`` sub-command."""
    p = subparsers.add_parser("bench", help="time the control step and closed-loop runs")
    p.add_argument("--json", metavar="FILE|-", help="write the results as JSON ('-': stdout)")
    p.add_argument("--robots", default=",".join(c[0] for c in CASES), metavar="a,b",
                   help="cases to run (default: exo2dof,ur5,panda)")
    p.add_argument("--controllers", default=",".join(CONTROLLERS), metavar="a,b",
                   help="controllers to time (default: afrbc,region,dls)")
    p.add_argument("--steps", type=whole_number(10, 1_000_000), default=3000,
                   help="timed control steps per case (default 3000)")
    p.add_argument("--duration", type=number(minimum=0.001, maximum=3600.0), default=20.0,
                   help="length of the closed-loop run for the realtime factor [s] "
                        "(default 20)")
    p.set_defaults(func=cmd_bench)
    return p


def cmd_bench(args: argparse.Namespace) -> int:
    """Run the benchmark; print a table; write JSON if asked."""
    from elregion.exceptions import InvalidParameter
    from elregion.io import check_output_path, write_json
    from elregion.registry import available_controllers

    check_output_path(args.json, what="--json")
    names = {c[0]: c for c in CASES}
    robots = [r for r in args.robots.split(",") if r]
    bad = [r for r in robots if r not in names]
    if bad or not robots:
        raise InvalidParameter("--robots", args.robots, f"a list of {', '.join(names)}")
    ctrls = [c for c in args.controllers.split(",") if c]
    if not ctrls or any(c not in available_controllers() for c in ctrls):
        raise InvalidParameter("--controllers", args.controllers,
                               f"a list of {', '.join(available_controllers())}")
    if args.steps < 10 or not (args.duration > 0):
        raise InvalidParameter("--steps/--duration", (args.steps, args.duration),
                               "at least 10 steps and a positive duration")
    rows = []
    for robot in robots:
        _, config, preset = names[robot]
        for c in ctrls:
            if args.json != "-":
                print(f"bench: {robot} {c} ...", file=sys.stderr, flush=True)
            for path in ("python", "compiled"):
                row = bench_case(config, preset, c, steps=args.steps, duration=args.duration,
                                 path=path)
                if row is not None:
                    rows.append(row)
    discovery = [bench_discovery(names[r][1], names[r][2]) for r in robots]
    plant = [bench_plant(names[r][1], names[r][2], steps=args.steps) for r in robots]
    threads = bench_threads(*names[robots[0]][1:], duration=args.duration)
    data: dict[str, Any] = {"machine": machine(), "cases": rows, "fuzzy": bench_fuzzy(),
                            "discovery": discovery, "plant": plant, "threads": threads}
    if args.json:
        write_json(args.json, data)
    if args.json != "-":
        print(f"{data['machine']['cpu']}, {data['machine']['cores']} cores, Python "
              f"{data['machine']['python']}, Pinocchio {data['machine']['pinocchio']}")
        print(_table(rows))
        print("one fuzzy evaluation: " + ", ".join(f"{r['system']} {r['us']:.1f} µs"
                                                  for r in data["fuzzy"]))
        print("plant step (RK4 on ABA): " + ", ".join(
            f"{r['robot']} Python {r['python_us']:.1f} µs, compiled "
            + ("–" if r["compiled_us"] is None else f"{r['compiled_us']:.1f} µs")
            for r in plant))
        print("singular-set search: " + ", ".join(
            f"{r['robot']} {r['search_s']:.2f} s (cached {r['cached_s'] * 1e3:.1f} ms)"
            for r in discovery))
        print(f"{threads['runs']} runs of {threads['duration_s']:g} s ({threads['robot']}): "
              f"{threads['sequential_s']:.2f} s one after the other, "
              f"{threads['threads_s']:.2f} s in {threads['runs']} threads")
    return 0
