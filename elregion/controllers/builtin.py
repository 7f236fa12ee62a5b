"""Factories of the built-in controllers, as the registry calls them (``factory(context)``)."""

from __future__ import annotations

import dataclasses

from elregion.controllers.afrbc import AFRBC
from elregion.controllers.base import Controller
from elregion.controllers.dls import InverseJacobianControl
from elregion.controllers.transpose import TransposeControl
from elregion.registry import ControllerContext

__all__ = ["afrbc", "dls", "pinv", "region", "transpose"]


def afrbc(ctx: ControllerContext) -> Controller:
    """AFRBC with the scenario's ``regions``, ``task_space`` and ``afrbc`` sections."""
    sc = ctx.scenario
    return AFRBC(ctx.model, ctx.regions, ctx.task_regions, sc.regions, sc.task_space, ctx.params,
                 q_range=ctx.q_range, torque_limit=ctx.torque_limit, name=ctx.name)


def region(ctx: ControllerContext) -> Controller:
    """AFRBC with its fuzzy tuners off: β/η, k_p, k_x fixed at their configured values."""
    sc = ctx.scenario
    fixed_regions = dataclasses.replace(sc.regions, tuning="off")
    fixed_task = dataclasses.replace(sc.task_space, tune_kp=False, tune_kx=False)
    return AFRBC(ctx.model, ctx.regions, ctx.task_regions, fixed_regions, fixed_task,
                 ctx.params, q_range=ctx.q_range, torque_limit=ctx.torque_limit, name=ctx.name)


def dls(ctx: ControllerContext) -> Controller:
    """Task-space computed torque with the damped least-squares inverse."""
    return InverseJacobianControl(ctx.model, ctx.params, damped=True,
                                  torque_limit=ctx.torque_limit)


def pinv(ctx: ControllerContext) -> Controller:
    """Task-space computed torque with the plain (pseudo-)inverse."""
    return InverseJacobianControl(ctx.model, ctx.params, damped=False,
                                  torque_limit=ctx.torque_limit)


def transpose(ctx: ControllerContext) -> Controller:
    """Jacobian-transpose PD with gravity compensation."""
    return TransposeControl(ctx.model, ctx.params, torque_limit=ctx.torque_limit)
