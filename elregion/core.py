"""The compiled core (``elregion._core``) and the choice between it and the Python reference.

What the core computes (C++17 on Pinocchio's headers, nanobind, built by ``pip install .``;
sources in ``src/``):

* the Pinocchio plant's step — classic RK4 on the articulated-body algorithm of the true model,
  with the plant's viscous and smooth Coulomb friction at every stage, τ_e in its window and
  the hard joint stops (``src/plant.cpp``, ``src/loop.cpp``);
* the built-in controllers' law — ``afrbc`` and ``region`` (``src/afrbc.cpp``, every tuning,
  approximator and region the package builds, on arms of up to 16 joints; the kinematic
  Hessian of a measure region in ``src/measure.cpp``), ``dls``, ``pinv``, ``transpose`` and
  ``servo`` (``src/controllers.cpp``), on the controller's own model (``src/arm.cpp``), with
  no heap allocation in a step;
* the closed loop of :func:`elregion.sim.simulate` with its logging, the GIL released
  (``src/loop.cpp``): measurement noise drawn up front by numpy from the seed and passed in,
  the measurement delay, both saturations, the divergence checks; every 1000 samples it takes
  the GIL to let a Ctrl-C through and to report progress. Only the regions' ρ is taken
  afterwards, in Python, from the logged states.

The Python code stays the readable reference: every function of the core names the Python one
it follows and does the same operations in the same order, and ``tests/test_core.py`` runs
every bundled preset, the options one by one and every arm of the zoo through both paths
(trajectories to 1e-9 rad, every metric to 1e-9 relative). A controller registered from
Python, a subclass that overrides ``compute``, the MuJoCo plant and a configuration the core
does not cover run in the Python loop (:meth:`elregion.controllers.base.Controller.compiled`
returns None for them).

Which path runs is chosen by the environment variable ``ELREGION_CORE``:

* unset or ``auto`` — the core when it is importable and supports the robot's joints, else the
  Python path, with a one-line notice on stderr (once per process) when the extension is
  missing;
* ``python`` — always the Python reference;
* ``compiled`` — the core, or a :class:`~elregion.exceptions.ConfigError` saying why not.

A model the core cannot rebuild (a joint type other than revolute or prismatic, aligned or not)
runs on the Python path, silently under ``auto``.
"""

from __future__ import annotations

import os
import sys
from types import ModuleType
from typing import Any

import numpy as np

from elregion.exceptions import ConfigError

__all__ = ["CORE_ENV", "arm_core", "controller_core", "core_mode", "load_core", "model_spec",
           "plant_core", "supported"]

CORE_ENV = "ELREGION_CORE"
_MODES = ("auto", "python", "compiled")
_SUPPORTED = frozenset({"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelPX",
                        "JointModelPY", "JointModelPZ", "JointModelRevoluteUnaligned",
                        "JointModelPrismaticUnaligned"})
_noticed = False


def core_mode() -> str:
    """``auto``, ``python`` or ``compiled``, from ``ELREGION_CORE`` (see the module docstring)."""
    mode = os.environ.get(CORE_ENV, "auto").strip().lower() or "auto"
    if mode not in _MODES:
        raise ConfigError(f"{CORE_ENV}={mode!r}: expected one of {', '.join(_MODES)}")
    return mode


def load_core() -> ModuleType | None:
    """The extension module under the current mode, or None for the Python path."""
    global _noticed
    mode = core_mode()
    if mode == "python":
        return None
    try:
        from elregion import _core
    except ImportError as e:
        if mode == "compiled":
            raise ConfigError(f"{CORE_ENV}=compiled but the compiled core cannot be imported "
                              f"({e}); reinstall with `pip install .`") from None
        if not _noticed:
            _noticed = True
            print(f"elregion: the compiled core is not available ({e}); using the Python "
                  f"reference ({CORE_ENV}=python silences this)", file=sys.stderr)
        return None
    return _core


def plant_core(model: Any, viscous: np.ndarray, coulomb: np.ndarray,
               coulomb_speed: float) -> Any | None:
    """A compiled plant of the Pinocchio ``model`` with this friction, or None (Python path).

    Args:
        model: The plant's ``pinocchio.Model`` (armature and gravity included).
        viscous: Viscous friction per joint [N·m·s/rad], shape (nv,).
        coulomb: Coulomb friction per joint [N·m], shape (nv,).
        coulomb_speed: Speed of the smooth Coulomb law's tanh [rad/s].

    Raises:
        ConfigError: ``ELREGION_CORE=compiled`` and the core is missing or cannot rebuild the
            model.
    """
    core = load_core()
    if core is None:
        return None
    if not supported(model):
        if core_mode() == "compiled":
            kinds = [j.shortname() for j in model.joints][1:]
            unsupported = sorted(set(kinds) - _SUPPORTED)
            raise ConfigError(f"{CORE_ENV}=compiled: the compiled core has no joint of type "
                              f"{', '.join(unsupported) or 'with nq != nv'}")
        return None
    return core.PlantCore(model_spec(core, model), np.asarray(viscous, dtype=float),
                          np.asarray(coulomb, dtype=float), float(coulomb_speed))


def supported(model: Any) -> bool:
    """Whether the core can rebuild this ``pinocchio.Model`` (revolute/prismatic joints)."""
    kinds = [j.shortname() for j in model.joints][1:]
    return not (set(kinds) - _SUPPORTED) and model.nq == model.nv


def model_spec(core: ModuleType, model: Any) -> Any:
    """The core's description of a Pinocchio model: joints, placements, inertias, armature."""
    kinds = [j.shortname() for j in model.joints][1:]
    joints = list(model.joints)[1:]
    axes = [np.asarray(j.extract().axis, dtype=float) if k.endswith("Unaligned") else
            np.zeros(3) for j, k in zip(joints, kinds)]
    placements = list(model.jointPlacements)[1:]
    inertias = list(model.inertias)[1:]
    return core.ModelSpec(
        kinds, [int(p) for p in list(model.parents)[1:]],
        [np.asarray(p.rotation, dtype=float) for p in placements],
        [np.asarray(p.translation, dtype=float) for p in placements], axes,
        [float(i.mass) for i in inertias], [np.asarray(i.lever, dtype=float) for i in inertias],
        [np.asarray(i.inertia, dtype=float) for i in inertias],
        np.asarray(model.armature, dtype=float), np.asarray(model.gravity.linear, dtype=float))


def arm_core(robot: Any) -> Any | None:
    """The core's copy of a :class:`elregion.robot.Robot` (model, task frame, task space).

    None when the core does not run (the Python path) or cannot rebuild the model.

    Raises:
        ConfigError: ``ELREGION_CORE=compiled`` and the core is missing or cannot rebuild it.
    """
    core = load_core()
    if core is None:
        return None
    model = robot.model
    if not supported(model):
        if core_mode() == "compiled":
            raise ConfigError(f"{CORE_ENV}=compiled: the compiled core cannot rebuild "
                              f"{robot.name}'s joints")
        return None
    frame = model.frames[robot.frame_id]
    return core.ArmCore(model_spec(core, model), int(frame.parentJoint),
                        np.asarray(frame.placement.rotation, dtype=float),
                        np.asarray(frame.placement.translation, dtype=float),
                        np.asarray(robot._scaled_selection, dtype=float),
                        robot.task.kind == "pose")


def controller_core(ctrl: Any, implemented: type) -> tuple[ModuleType, Any] | None:
    """The core module and the core's copy of ``ctrl.model``, if the core may run ``ctrl``.

    None when ``type(ctrl)`` replaces ``compute`` or ``advance`` of ``implemented`` (the class
    whose law the core implements: a subclass with its own law runs in Python), when the core
    does not run, or when it cannot rebuild the model.
    """
    own = type(ctrl)
    if any(getattr(own, name) is not getattr(implemented, name)
           for name in ("compute", "advance")):
        return None
    arm = arm_core(ctrl.model)
    core = load_core()
    return None if arm is None or core is None else (core, arm)
