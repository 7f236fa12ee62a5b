"""Controllers: AFRBC and the baselines a control engineer would compare it with.

* ``afrbc`` — the adaptive fuzzy-region-based controller (:class:`AFRBC`);
* ``region`` — the same with fixed coefficients (no fuzzy tuning): the paper's predecessors;
* ``dls`` — task-space computed torque with a damped least-squares inverse, variable damping;
* ``pinv`` — the same with the plain inverse Jacobian;
* ``transpose`` — Jacobian-transpose PD with gravity compensation.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from elregion.controllers.afrbc import AFRBC
from elregion.controllers.base import Controller, Output
from elregion.controllers.dls import InverseJacobianControl
from elregion.controllers.transpose import TransposeControl
from elregion.exceptions import InvalidParameter

__all__ = [
    "AFRBC",
    "CONTROLLERS",
    "Controller",
    "InverseJacobianControl",
    "Output",
    "TransposeControl",
    "make_controller",
]

CONTROLLERS = ("afrbc", "region", "dls", "pinv", "transpose")


def make_controller(name: str, scenario, model, regions: Sequence, task_regions: Sequence, *,
                    q_range: np.ndarray | None = None,
                    torque_limit: np.ndarray | None = None) -> Controller:
    """The controller ``name`` configured by ``scenario`` for ``model``.

    Args:
        name: One of :data:`CONTROLLERS`.
        scenario: A :class:`~elregion.config.Scenario` (its ``regions``, ``task_space``,
            ``afrbc``, ``dls`` and ``transpose`` parameters are used).
        model: The controller's robot model.
        regions: Joint-space singular regions.
        task_regions: Internal task-space regions.
        q_range: Per-joint range of the approximator's q sets [rad], shape (n, 2).
        torque_limit: Output saturation [N·m].
    """
    if name == "afrbc":
        return AFRBC(model, regions, task_regions, scenario.regions, scenario.task_space,
                     scenario.afrbc, q_range=q_range, torque_limit=torque_limit)
    if name == "region":
        fixed_regions = dataclasses.replace(scenario.regions, tuning="off")
        fixed_task = dataclasses.replace(scenario.task_space, tune_kp=False, tune_kx=False)
        return AFRBC(model, regions, task_regions, fixed_regions, fixed_task, scenario.afrbc,
                     q_range=q_range, torque_limit=torque_limit, name="region")
    if name in ("dls", "pinv"):
        return InverseJacobianControl(model, scenario.dls, damped=name == "dls",
                                      torque_limit=torque_limit)
    if name == "transpose":
        return TransposeControl(model, scenario.transpose, torque_limit=torque_limit)
    raise InvalidParameter("controller", name, f"one of {', '.join(CONTROLLERS)}")
