r"""The paper's potential energies and their gradients, with the printed errata fixed.

Joint space, eq. (15) and (27). For each singular region i with normalised distance ρ_i(q)
(:mod:`elregion.singular.measure`), region function f_i = s_i (1/ρ_i² − 1) (s_i = 1, or 1/b² for the
paper's (9)/(10)) and coefficient c_i (β for external, η for internal regions):

.. math::
    P_s = α_s \sum_i \frac{c_i}{N} \max(f_i, 0)^N, \qquad
    Δε_q = ∂P_s/∂q = α_s \sum_i c_i \max(f_i, 0)^{N-1} ∂f_i/∂q .

The raw gradient grows like ρ⁻⁵ near a set (10⁶·β at q2 = 0.05 rad with the printed
scaling), so each region's push may be capped at ``push_max`` [rad/s]: its magnitude is limited,
its direction kept. Because a capped 1-D field is still a gradient (of a potential with a linear
tail), the capped push of a set ``q_j = c`` remains the gradient of a potential.

Task space, eqs. (16)–(22) and (28)–(30), read as follows (docs/concepts/law.md lists every
departure from the print):

* tracking region (16): f_E = Σ_j (Δx_j / r)^{N_e} − 1 with a constant radius r [m];
* P_E (17) = (k_p/N)(1 − min(0, f_E)^N); its gradient is
  ``−k_p min(0, f_E)^{N−1} ∂f_E/∂Δx`` (erratum 1: the printed (29) has max and no minus sign,
  which switches the tracking pull off inside the region and on outside it; ``printed`` keeps it);
* internal task-space region i (18)–(20) around x_r with radius a < a_r (transition):
  f_IR = Σ_j ((x_j − x_rj)/a_r)^{N_i} − 1, c = (a^{N_i} − a_r^{N_i})/a_r^{N_i},
  P_I = (k_x/N²) min(0, min(0, f_IR)^N − c^N)^N, zero inside radius a, constant
  P_I^out = (k_x/N²) c^{N²} outside a_r; the gradient uses ∂f_IR (erratum 6: (30) writes ∂f_I);
* combination (22), normalised reading: P_x = α_x [P_E Π_i g_i + (k_p/N) Σ_i k_xi (1 − g_i)]
  with the gates g_i = P_I/P_I^out ∈ [0, 1]. Outside every internal region P_x = α_x P_E; inside
  one the tracking pull is off and P_x is the constant α_x (k_p/N) k_xi, at least the largest
  value P_E takes (k_p/N, k_xi ≥ 1), so the transition always repels from x_r, the harder the
  larger k_xi. As printed, (22) multiplies P_E by the raw P_Ii (from i = 0) and adds the
  constant (k_x/N) Σ c^N, which does not match P_I^out: with a large tracking error P_E exceeds
  it and the internal region becomes a potential well that captures the arm (seen on the
  exoskeleton folded at q2 ≈ 2.9 rad). ``printed`` keeps the printed form.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from elregion.exceptions import InvalidParameter


class TaskSpaceRegion(Protocol):
    """What a potential reads of an internal task region (elregion.regions.TaskSpaceRegion)."""

    center: np.ndarray
    a: float
    a_r: float
    Ni: int

    @property
    def c(self) -> float:
        """(a^Ni − a_r^Ni)/a_r^Ni."""

__all__ = [
    "JointPush",
    "TaskPull",
    "check_order",
    "internal_task_potential",
    "joint_push",
    "region_push",
    "region_push_factor",
    "task_pull",
    "tracking_potential",
]


def check_order(N: int) -> None:
    """Refuse an order N of the potentials that is not an even integer ≥ 2."""
    if isinstance(N, bool) or not isinstance(N, (int, np.integer)) or N < 2 or N % 2:
        raise InvalidParameter("N", N, "an even integer >= 2 (paper Sec. III)")


@dataclass(frozen=True)
class JointPush:
    """Joint-space push of the singular regions at one configuration.

    Attributes:
        push: Δε_q, shape (n,).
        potential: P_s [same units as the push times rad].
        rho: Normalised distance to each region, shape (k,).
        f: Region function values, shape (k,) (≥ 0 inside).
        capped: Which regions' push hit ``push_max``, shape (k,).
    """

    push: np.ndarray
    potential: float
    rho: np.ndarray
    f: np.ndarray
    capped: np.ndarray


def region_push_factor(rho: float, scale: float, coefficient: float, alpha_s: float,
                       N: int) -> tuple[float, float]:
    """One region's α_s c max(f, 0)^{N−1} ∂f/∂ρ and its potential α_s c max(f, 0)^N / N.

    The push of the region is the factor times ∂ρ/∂q (before any cap).
    """
    r = max(rho, 1e-12)
    f = scale * (1.0 / (r * r) - 1.0)
    if f <= 0.0:
        return 0.0, 0.0
    fn1 = f ** (N - 1)
    return alpha_s * coefficient * fn1 * scale * (-2.0 / (r * r * r)), \
        alpha_s * coefficient / N * fn1 * f


def region_push(rho: float, grad: np.ndarray, scale: float, coefficient: float, *,
                alpha_s: float, N: int, push_max: float = math.inf
                ) -> tuple[np.ndarray, float, bool]:
    """One region's push ∂P/∂q = factor · ∂ρ/∂q, capped at ``push_max``, and its potential.

    Args:
        rho: Normalised distance ρ ≥ 0.
        grad: ∂ρ/∂q, shape (n,) [1/rad].
        scale: s of f = s (1/ρ² − 1).
        coefficient: β or η, > 0.
        alpha_s: α_s > 0.
        N: Even order ≥ 2.
        push_max: Cap on ‖push‖ [rad/s] (``inf``: the paper's uncapped push).

    Returns:
        The push, shape (n,) (zero outside the region), the potential, and whether it was
        capped. A capped push along one joint is still a gradient (of a potential with a linear
        tail); a capped push along a varying direction is not.
    """
    factor, potential = region_push_factor(rho, scale, coefficient, alpha_s, N)
    if potential == 0.0:
        return np.zeros(len(grad)), 0.0, False
    g = factor * grad
    norm = math.sqrt(float(g @ g))
    if norm > push_max:
        return g * (push_max / norm), potential, True
    return g, potential, False


def joint_push(
    rho: Sequence[float],
    grad_rho: Sequence[np.ndarray],
    scales: Sequence[float],
    coefficients: Sequence[float],
    *,
    alpha_s: float,
    N: int = 2,
    push_max: float = np.inf,
) -> JointPush:
    """Δε_q of eq. (27) from each region's ρ and ∂ρ/∂q.

    Args:
        rho: Normalised distance ρ_i ≥ 0 of each region (ρ < 1 inside).
        grad_rho: ∂ρ_i/∂q, each shape (n,) [1/rad].
        scales: s_i: 1 for f = 1/ρ² − 1, 1/b² for the paper's f = 1/d² − 1/b².
        coefficients: β_i or η_i, > 0.
        alpha_s: α_s > 0.
        N: Even order ≥ 2.
        push_max: Cap on each region's ‖push‖ [rad/s] (``inf``: the paper's uncapped push).
    """
    check_order(N)
    n = len(grad_rho[0]) if len(grad_rho) else 0
    push = np.zeros(n)
    potential = 0.0
    k = len(rho)
    f_all = np.empty(k)
    capped = np.zeros(k, dtype=bool)
    for i in range(k):
        r = max(float(rho[i]), 1e-12)
        f_all[i] = scales[i] * (1.0 / (r * r) - 1.0)
        g, pot, capped[i] = region_push(r, np.asarray(grad_rho[i], dtype=float), scales[i],
                                        coefficients[i], alpha_s=alpha_s, N=N,
                                        push_max=push_max)
        push += g
        potential += pot
    return JointPush(push=push, potential=potential, rho=np.asarray(rho, dtype=float), f=f_all,
                     capped=capped)


def tracking_potential(
    dx: np.ndarray, radius: float, k_p: float, *, N: int = 2, Ne: int = 2, printed: bool = False
) -> tuple[float, np.ndarray, float]:
    """P_E (17), its gradient ∂P_E/∂Δx (29, corrected unless ``printed``) and f_E (16).

    Args:
        dx: Task error Δx = x − x_d [m], shape (m,).
        radius: Tracking-region radius r = x_b − x_d [m] (the same on every axis).
        k_p: Coefficient k_p > 0.
        N: Even order ≥ 2 of the potential.
        Ne: Even order ≥ 2 of the region function.
        printed: Use the gradient exactly as printed in (29): k_p max(0, f_E)^{N−1} ∂f_E/∂Δx.
    """
    u = dx / radius
    if Ne == 2:  # the common case, with fewer array operations (this runs at 1 kHz)
        f_e = float(u @ u) - 1.0
        dfe = u * (2.0 / radius)
    else:
        f_e = float(np.sum(u**Ne)) - 1.0
        dfe = Ne * u ** (Ne - 1) / radius
    m = min(0.0, f_e)
    potential = k_p / N * (1.0 - m**N)
    if printed:
        grad = dfe * (k_p * max(0.0, f_e) ** (N - 1))
    else:
        grad = dfe * (-k_p * m ** (N - 1))
    return potential, grad, f_e


def internal_task_potential(
    x: np.ndarray, region: TaskSpaceRegion, k_x: float, *, N: int = 2
) -> tuple[float, np.ndarray, float]:
    """P_I (20) of one internal region, its gradient ∂P_I/∂x (30, with ∂f_IR) and P_I^out.

    Args:
        x: Task position along the translation axes [m], shape (mp,).
        region: The region.
        k_x: Coefficient k_x > 0.
        N: Even order ≥ 2.
    """
    Ni = region.Ni
    v = (x - region.center) / region.a_r
    f_ir = (float(v @ v) if Ni == 2 else float(np.sum(v**Ni))) - 1.0
    c = region.c
    outside = k_x / N**2 * c ** (N * N)
    if f_ir >= 0.0:  # outside the transition region: constant
        return outside, _ZERO_LIKE(x), outside
    h = f_ir**N - c**N
    if h >= 0.0:  # inside the internal region: zero
        return 0.0, _ZERO_LIKE(x), outside
    potential = k_x / N**2 * h**N
    dfir = v * (2.0 / region.a_r) if Ni == 2 else Ni * v ** (Ni - 1) / region.a_r
    return potential, dfir * (k_x * h ** (N - 1) * f_ir ** (N - 1)), outside


def _ZERO_LIKE(x: np.ndarray) -> np.ndarray:  # noqa: N802 - reads as a constant
    return np.zeros(x.shape)


@dataclass(frozen=True)
class TaskPull:
    """Task-space pull at one state.

    Attributes:
        pull: Δε_x, shape (m,).
        potential: P_x.
        f_e: Tracking-region function f_E (< 0 inside the tracking region).
        gates: g_i = P_I/P_I^out of each internal region (0 inside, 1 outside), shape (k,).
    """

    pull: np.ndarray
    potential: float
    f_e: float
    gates: np.ndarray


def task_pull(
    dx: np.ndarray,
    x_pos: np.ndarray,
    position_rows: np.ndarray,
    regions: Sequence[TaskSpaceRegion],
    k_p: float,
    k_x: Sequence[float],
    *,
    alpha_x: float,
    radius: float,
    N: int = 2,
    Ne: int = 2,
    printed: bool = False,
) -> TaskPull:
    """Δε_x = ∂P_x/∂x of eq. (28) (normalised reading unless ``printed``).

    Args:
        dx: Task error Δx [m], shape (m,).
        x_pos: Task position along the translation axes [m], shape (mp,).
        position_rows: Boolean mask (m,) of the translation rows of the task.
        regions: Internal task-space regions.
        k_p: Coefficient of the tracking potential.
        k_x: Coefficient of each internal region.
        alpha_x: α_x > 0.
        radius: Tracking-region radius [m].
        N: Even order ≥ 2.
        Ne: Even order ≥ 2 of the tracking region.
        printed: Use (22) and (29) as printed (raw product, max in the gradient).
    """
    pe, dpe, f_e = tracking_potential(dx, radius, k_p, N=N, Ne=Ne, printed=printed)
    k = len(regions)
    if k == 0:
        return TaskPull(pull=alpha_x * dpe, potential=alpha_x * pe, f_e=f_e, gates=_NO_GATES)
    values, grads, outs = [], [], []
    for region, kx in zip(regions, k_x):
        p, g, out = internal_task_potential(x_pos, region, kx, N=N)
        values.append(p)
        grads.append(g)
        outs.append(out)
    if printed:
        gates = values
        dgates = grads
        # −Σ_i P_Ii (+ the printed constant): its gradient −Σ_i ∂P_Ii.
        levels = [1.0] * k
    else:
        gates = [v / o for v, o in zip(values, outs)]
        dgates = [g / o for g, o in zip(grads, outs)]
        # (k_p/N) Σ_i k_xi (1 − g_i): its gradient −(k_p/N) Σ_i k_xi ∂g_i.
        levels = [k_p / N * kx for kx in k_x]
    prod = math.prod(gates)
    pull = dpe * prod
    potential = pe * prod
    for i in range(k):
        if printed:
            potential -= values[i]
            repel = grads[i]
        else:
            potential += levels[i] * (1.0 - gates[i])
            repel = dgates[i] * levels[i]
        if not dgates[i].any():
            continue
        others = math.prod(gates[:i] + gates[i + 1:])
        # P_E Σ_i ∂g_i Π_{j≠i} g_j minus the repulsion: both act on the translation rows only.
        pull[position_rows] += pe * others * dgates[i] - repel
    if printed:
        potential += sum(kx / N * r.c**N for r, kx in zip(regions, k_x))
    return TaskPull(pull=alpha_x * pull, potential=alpha_x * potential, f_e=f_e,
                    gates=np.array(gates))


_NO_GATES = np.zeros(0)
