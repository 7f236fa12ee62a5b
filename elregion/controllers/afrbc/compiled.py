"""AFRBC in the compiled core: the description of a controller that ``src/afrbc.cpp`` runs.

:func:`afrbc_core` turns an :class:`~elregion.controllers.afrbc.controller.AFRBC` into the
core's ``AFRBCCore`` with the same gains, regions, fuzzy systems, approximator and filters, or
returns None when the core does not implement the configuration; the Python controller then
runs in the Python loop, as it always can. The core covers what the bundled presets use and
more: any arm, redundant ones with the push and posture through the task's null space (and the
external push in the full joint space if asked); every region (sets ``q_j = c`` and
``q_D = c_D``, joint limits, coupled sets on the singularity measure with its gradient from the
kinematic Hessian); every tuning (``off``, ``region``, the paper's Tables I/II), every α1 and
feedforward choice, both approximators (per joint, or the ``full`` basis over every input),
internal task-space regions, the torque budget and guard, the σ-modification and the
measurement filter. Not in the core: a region type of one's own, and arms of more than 16
joints.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from elregion.core import controller_core, load_core
from elregion.fuzzy import RegionTuner, kp_system, kx_system, table_i_system, table_ii_system
from elregion.fuzzy.rules import RuleBase
from elregion.regions import JointLimitRegion, JointRegion, MeasureRegion, ValueRegion

__all__ = ["afrbc_core", "afrbc_spec", "unsupported"]


def unsupported(ctrl: Any) -> str | None:
    """Why the core cannot run this AFRBC (None: it can)."""
    core = load_core()
    if core is not None and ctrl.model.n > core.AFRBC_MAX_JOINTS:
        return f"more than {core.AFRBC_MAX_JOINTS} joints (its vectors are inline)"
    approx = ctrl.approximator
    if core is not None and approx is not None and approx.full and (
            max(approx._full_basis.sizes) > core.FUZZY_MAX_SETS
            or approx.rows > core.FUZZY_MAX_RULES):
        return (f"a full basis beyond {core.FUZZY_MAX_SETS} sets per input or "
                f"{core.FUZZY_MAX_RULES} rules")
    for region in ctrl.regions:
        if type(region) not in (JointRegion, JointLimitRegion, ValueRegion, MeasureRegion):
            return f"a region of type {type(region).__name__}"
    return None


def _fuzzy_input(core: Any, var: Any) -> Any:
    """The core's copy of a fuzzy variable (its universe, centres and Gaussian widths)."""
    fi = core.FuzzyInput()
    fi.gaussian = var.kind == "gaussian"
    fi.lo, fi.hi = float(var._lo), float(var._hi)
    fi.centres = [float(c) for c in var._ct]
    fi.sigmas = [float(s) for s in var._st]
    return fi


def _rule_base(core: Any, system: RuleBase) -> Any:
    """The core's copy of a two-input rule base (its firing sets and consequent values)."""
    out = core.RuleBase2()
    out.x1, out.x2 = (_fuzzy_input(core, var) for var in system.inputs)
    out.rows = np.asarray(system._values, dtype=float)
    out.product = system.inference == "product"
    return out


def afrbc_core(ctrl: Any) -> tuple[Any, tuple[str, ...]] | None:
    """The core's AFRBC for ``ctrl`` and the channels it logs, or None (see the docstring)."""
    from elregion.controllers.afrbc.controller import AFRBC  # it imports this module lazily

    found = None if unsupported(ctrl) is not None else controller_core(ctrl, AFRBC)
    if found is None:
        return None
    core, arm = found
    return core.AFRBCCore(arm, afrbc_spec(ctrl, core)), tuple(ctrl.channels)


def afrbc_spec(ctrl: Any, core: Any) -> Any:
    """The core's ``AFRBCSpec`` of ``ctrl``: its gains, regions, fuzzy systems and filters."""
    rp, tp, p, n = ctrl.rp, ctrl.tp, ctrl.p, ctrl.model.n
    s = core.AFRBCSpec()
    s.w_A = float(ctrl.w_A)
    s.K2_matrix = bool(ctrl.K2_matrix)
    s.K2_bandwidth = float(p.K2_bandwidth)
    s.K2 = np.zeros(n) if ctrl.K2_matrix else np.asarray(ctrl.K2, dtype=float)
    s.Lambda = np.asarray(ctrl.Lambda, dtype=float)
    s.boundary_layer = float(p.boundary_layer)
    s.torque_limit = np.asarray(ctrl.torque_limit, dtype=float)
    s.has_budget = ctrl.budget is not None
    s.budget = np.zeros(n) if ctrl.budget is None else np.asarray(ctrl.budget, dtype=float)
    s.guard = bool(ctrl.guard)
    setattr(s, "yield", bool(ctrl._yield))  # a Python keyword
    s.push_band = float(ctrl._push_band)
    s.push_margin = float(rp.push_margin)
    tuners = {"external": RegionTuner("external", rate_scale=rp.rate_scale,
                                      out_max=rp.beta_max),
              "internal": RegionTuner("internal", rate_scale=rp.rate_scale,
                                      out_max=rp.beta_max)}
    s.tuner_external = _rule_base(core, tuners["external"].rule_base)
    s.tuner_internal = _rule_base(core, tuners["internal"].rule_base)
    s.tuner_out_min = float(tuners["external"].out_min)
    s.table_i, s.table_ii = _rule_base(core, table_i_system), _rule_base(core, table_ii_system)
    regions = []
    for region, passable in zip(ctrl.regions, ctrl.pushes.passable):
        spec = core.RegionSpec()
        spec.radius, spec.scale, spec.passable = float(region.radius), float(region.scale), \
            bool(passable)
        spec.external = region.kind == "external"
        if isinstance(region, JointLimitRegion):
            spec.shape, spec.joint, spec.value, spec.upper = 1, region.joint, region.bound, \
                region.upper
            spec.tuner, spec.fixed = 0, float(rp.limit_coefficient)
        else:
            if isinstance(region, JointRegion):
                spec.shape, spec.joint, spec.value, spec.revolute = 0, region.joint, \
                    region.value, region.revolute
            elif isinstance(region, ValueRegion):
                spec.shape = 2
                spec.joints = [int(j) for j in region.joints]
                spec.values = [float(v) for v in region.values]
                spec.revolutes = [bool(r) for r in region.revolute]
            else:  # MeasureRegion: the measure, its calibration and the factors divided out
                spec.shape, spec.measure, spec.s_b = 3, region.measure.kind, float(region.s_b)
                spec.joints = [int(j) for j, _ in region.factors]
                spec.values = [float(c) for _, c in region.factors]
            if rp.tuning == "off":
                spec.tuner = 0
                spec.fixed = float(rp.beta if region.kind == "external" else rp.eta)
            elif rp.tuning == "tables" and isinstance(region, JointRegion):
                spec.tuner = 3 if region.kind == "external" else 4
            else:
                spec.tuner = 1 if region.kind == "external" else 2
        regions.append(spec)
    s.regions = regions
    s.null_damping, s.posture_gain = float(p.null_damping), float(p.posture_gain)
    s.full_external = bool(ctrl.pushes.full_external)
    s.side_band, s.alpha_s, s.push_max = float(rp.side_band), float(rp.alpha_s), \
        float(rp.push_max)
    s.pass_band, s.N = float(rp.pass_band), int(rp.N)
    lo, hi = rp.tuning_band
    s.tuning_lo, s.tuning_span = float(lo), float(hi - lo)
    s.tuning_filter = float(p.tuning_filter)
    s.mp = int(ctrl._pos_rows.sum())
    s.tune_kp, s.tune_kx, s.printed = bool(tp.tune_kp), bool(tp.tune_kx), bool(tp.printed)
    s.k_p, s.k_x, s.alpha_x = float(tp.k_p), float(tp.k_x), float(tp.alpha_x)
    s.radius, s.pull_max, s.Ne = float(ctrl.tracking_radius), float(tp.pull_max), int(tp.Ne)
    s.kp_system, s.kx_system = _rule_base(core, kp_system), _rule_base(core, kx_system)
    task_regions = []
    for region in ctrl.task_regions:
        spec = core.TaskRegionSpec()
        spec.center = np.asarray(region.center, dtype=float)
        spec.a, spec.a_r, spec.c, spec.Ni = float(region.a), float(region.a_r), \
            float(region.c), int(region.Ni)
        task_regions.append(spec)
    s.task_regions = task_regions
    s.alpha1 = ("min_norm", "simple", "projected", "resolved").index(p.alpha1)
    s.alpha1_eps, s.error_rate = float(p.alpha1_eps), float(p.error_rate)
    s.ff_sigma_threshold, s.ff_lambda_max = float(p.ff_sigma_threshold), float(p.ff_lambda_max)
    s.use_nominal = bool(ctrl.use_nominal)
    s.alpha_dot_filtered = p.alpha_dot == "filtered"
    s.alpha_dot_filter = float(p.alpha_dot_filter)
    approx = ctrl.approximator
    s.fuzzy = approx is not None
    if approx is not None and approx.full:
        s.basis_full = True
        s.full_inputs = [_fuzzy_input(core, var) for var in approx._full_basis.variables]
    elif approx is not None:
        basis = approx._joint_basis
        s.basis_lo, s.basis_hi = basis._lo1.astype(float), basis._hi1.astype(float)
        s.basis_centres = np.asarray(basis._centres, dtype=float)
        s.basis_inv_w = np.asarray(basis._inv_w, dtype=float).reshape(n)
        s.basis_dq = basis._dq is not None
        if basis._dq is not None:
            dlo, dhi, dcentres, dinv = basis._dq
            s.dq_lo, s.dq_hi, s.dq_centres, s.dq_inv_w = float(dlo), float(dhi), \
                np.asarray(dcentres, dtype=float), float(dinv)
    if approx is not None:
        s.gamma = np.asarray(approx.gamma, dtype=float)
        s.theta_max = np.asarray(approx.theta_max, dtype=float)
        s.leakage = float(approx.leakage)
        s.theta_bounded = bool(approx._bounded)
    f = ctrl.measurement_filter
    s.tau_v, s.omega_q = float(f.tau_v), float(f.omega_q) if math.isfinite(f.omega_q) \
        else math.inf
    s.predict = bool(ctrl.predict)
    s.log_theta = "theta" in ctrl.channels
    return s
