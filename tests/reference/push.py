r"""The joint-space push Δε_q (27) of AFRBC: every region's push with its tuned β/η.

For region i with geometry (ρ_i, ∂ρ_i/∂q, approach rate) from :meth:`Region.geometry`, the
fuzzy tuner gives the coefficient c_i (β for external, η for internal regions), at most the
cap that keeps the push's stiffness where it starts within what the velocity loop holds
(derived by the law, ``coefficient_cap`` in ``src/core/afrbc.cpp``), low-passed with
time constant ``tuning_filter`` (it depends on velocities and otherwise closes a fast loop that
chatters at 1 kHz), and :meth:`Region.push` gives that region's capped push and potential —
the same method the finite-difference tests check. Nothing here keeps state: the filter values
and the side each push pointed to come in and go out as arrays.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from elregion.fuzzy import RegionTuner, table_i_system, table_ii_system
from elregion.regions import JointRegion, Region
from elregion.scenario.params import RegionParams
from elregion.singular.measure import wrap_angle
from tests.reference.state import lowpass

__all__ = ["PushResult", "RegionPushes"]

Tuner = Callable[[np.ndarray, np.ndarray, float, float], float]


class PushResult(NamedTuple):
    """The push of every region at one sample.

    Attributes:
        push: Sum of the pushes that act through the task's null space on a redundant robot
            (all of them otherwise) [rad/s], shape (n,).
        full: Sum of the pushes that act in the full joint space (``external_push = full``),
            shape (n,), or None.
        potential: P_s.
        rho: ρ of every region, shape (r,).
        coefficients: The β/η each region used (1 outside the region), shape (r,).
        filtered: The low-passed coefficients to keep (unchanged outside), shape (r,).
        side: The push direction of each region (zero row outside), shape (r, n).
        weight: How much of each region's push acts, shape (r,): 1, or less for a region the
            reference passes through (``regions.pass_through``), 0 while q_d is inside it.
    """

    push: np.ndarray
    full: np.ndarray | None
    potential: float
    rho: np.ndarray
    coefficients: np.ndarray
    filtered: np.ndarray
    side: np.ndarray
    weight: np.ndarray


def make_tuner(region: Region, params: RegionParams) -> Tuner:
    """The coefficient β/η of ``region`` as a function of (q, q̇, ρ, approach rate)."""
    if region.kind == "limit":  # a joint limit: a plain barrier, no fuzzy tuning
        return lambda q, dq, rho, approach: params.limit_coefficient
    fixed = params.beta if region.kind == "external" else params.eta
    if params.tuning == "off":
        return lambda q, dq, rho, approach: fixed
    if params.tuning == "tables" and isinstance(region, JointRegion):
        # The paper's Tables I/II on the joint's own angle and rate (external: q_j − c;
        # internal: measured from c − π, as the tables' universe is centred on q2 = π).
        j, c = region.joint, region.value
        if region.kind == "external":
            return lambda q, dq, rho, approach: float(table_i_system(wrap_angle(q[j] - c),
                                                                     dq[j]))
        return lambda q, dq, rho, approach: float(table_ii_system(
            wrap_angle(q[j] - c + np.pi), dq[j]))
    tuner = RegionTuner(region.kind, rate_scale=params.rate_scale, out_max=params.beta_max)
    # The tuner's distance universe [0, 1] is the band [lo, hi] of ρ in units of b: where the
    # arm is when the push and the pull meet (not deep inside, where it should never be).
    lo, hi = params.tuning_band
    grow = 1.0 + params.push_margin  # the controller's regions have radius (1 + margin)·b
    span = hi - lo

    def coefficient(q: np.ndarray, dq: np.ndarray, rho: float, approach: float) -> float:
        x = (rho * grow - lo) / span
        return float(tuner(x if x > 0.0 else 0.0, approach))

    return coefficient


class RegionPushes:
    """Δε_q (27) of a set of regions.

    Args:
        regions: The controller's regions (radius (1 + push_margin)·b).
        params: Region and potential parameters (α_s, N, caps, tuning, side band).
        n: Number of joints.
        full_external: Let external regions push in the full joint space (returned apart).
        tuning_filter: Time constant of the coefficients' low-pass [s] (0: none).
        coefficient_max: The largest coefficient of each region (the law's cap on the push's
            stiffness where it starts, derived in the core: ``law.coefficient_max``), shape
            (r,) (None: no cap).
    """

    def __init__(self, regions: Sequence[Region], params: RegionParams, n: int, *,
                 full_external: bool = False, tuning_filter: float = 0.0,
                 coefficient_max: Sequence[float] | None = None) -> None:
        self.regions = list(regions)
        self.params = params
        self.n = n
        self.full_external = full_external
        self.tuning_filter = tuning_filter
        self._tuners = [make_tuner(r, params) for r in self.regions]
        self.coefficient_max = [math.inf] * len(self.regions) if coefficient_max is None \
            else [float(c) for c in coefficient_max]
        # Regions the reference may pass through: around sets that bound no workspace
        # ("interior"), or none from outside ("inside").
        passes = {"interior": ("none",), "inside": ("none", "inner")}.get(params.pass_through, ())
        self.passable = [bool(r.sets) and all(s.boundary in passes for s in r.sets)
                         for r in self.regions]
        self._any_passable = any(self.passable)

    def __len__(self) -> int:
        return len(self.regions)

    def __call__(self, q: np.ndarray, dq: np.ndarray, h: float, filtered: np.ndarray,
                 side: np.ndarray, q_d: np.ndarray | None = None) -> PushResult:
        """The pushes at (q, q̇).

        A passable region (``regions.pass_through``) whose push would hold the arm out of a set
        the reference itself crosses yields to it: its push is scaled by a smoothstep of
        ρ(q_d), 0 for ρ(q_d) ≤ 1 and 1 from 1 + ``pass_band``, so the arm follows q_d through
        the set (on the damped resolved rate) and is pushed out again once q_d has left.

        Args:
            q: Joint positions [rad], shape (n,).
            dq: Joint velocities [rad/s], shape (n,).
            h: Time since the previous sample [s] (for the low-pass; ≤ 0 at the first).
            filtered: The coefficients' low-passed values so far, shape (r,) (NaN: none).
            side: Each region's push direction at the previous sample, shape (r, n).
            q_d: The desired posture [rad], shape (n,) (None: no region yields).
        """
        p = self.params
        r = len(self.regions)
        push = np.zeros(self.n)
        full = np.zeros(self.n) if self.full_external else None
        rho = np.empty(r)
        coefficients = np.ones(r)
        new_filtered = filtered.copy()
        new_side = np.zeros((r, self.n))
        weight = np.ones(r)
        potential = 0.0
        for i, (region, tuner) in enumerate(zip(self.regions, self._tuners)):
            rho_i = region.rho(q)  # cheap; the gradient (a kinematic Hessian) only inside
            rho[i] = rho_i
            if rho_i >= 1.0:
                continue
            if self._any_passable and q_d is not None and self.passable[i]:
                weight[i] = pass_weight(region.rho(q_d), p.pass_band)
                if weight[i] == 0.0:
                    continue
            geo = region.geometry(q, dq, side[i], p.side_band)
            raw = min(tuner(q, dq, geo.rho, geo.approach), self.coefficient_max[i])
            coef = lowpass(float(filtered[i]), raw, h, self.tuning_filter)
            new_filtered[i] = coefficients[i] = coef
            new_side[i] = geo.grad
            out = region.push(geo, weight[i] * coef, alpha_s=p.alpha_s, N=p.N,
                              push_max=weight[i] * p.push_max)
            if full is not None and region.kind == "external":
                full += out.push
            else:
                push += out.push
            potential += out.potential
        return PushResult(push, full, potential, rho, coefficients, new_filtered, new_side,
                          weight)


def pass_weight(rho_d: float, band: float) -> float:
    """How much of a passable region's push acts when q_d is at ρ_d: 0 inside, 1 beyond 1 + band."""
    x = (rho_d - 1.0) / band
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


def push_norm(result: PushResult) -> float:
    """‖Δε_q‖ of both parts [rad/s]."""
    total = float(result.push @ result.push)
    if result.full is not None:
        total += float(result.full @ result.full)
    return math.sqrt(total)
