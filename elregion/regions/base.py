"""The region interface: :class:`Region`, its geometry and push (see :mod:`elregion.regions`)."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from elregion.exceptions import InvalidParameter
from elregion.regions.potentials import region_push

if TYPE_CHECKING:
    from elregion.robot import Robot
    from elregion.singular.measure import SingularSet

__all__ = ["PASSES", "REGION_KINDS", "Region", "RegionGeometry", "RegionPush"]

REGION_KINDS = ("external", "internal", "limit")

PASSES = {"inside": ("none", "inner"), "interior": ("none",), "none": ()}
"""``regions.pass_through`` → the boundaries (``SingularSet.boundary``) of the sets whose
regions the reference may pass through: the push yields while q_d is inside, and an internal
set passed through gets no task-space region."""


def _wrap(d: float) -> float:
    """An angle [rad] wrapped to [−π, π) (a scalar, fast; the package's own)."""
    return (d + math.pi) % (2 * math.pi) - math.pi


class RegionGeometry(NamedTuple):
    """Where a configuration lies relative to a region.

    Attributes:
        rho: Normalised distance ρ ≥ 0 (< 1 inside).
        grad: ∂ρ/∂q [1/rad], shape (n,), pointing away from the set (on the side kept).
        approach: Rate at which the arm moves towards the set [rad/s] (−b ∂ρ/∂q · q̇).
    """

    rho: float
    grad: np.ndarray
    approach: float


class RegionPush(NamedTuple):
    """One region's push at one configuration.

    Attributes:
        push: Its part of Δε_q [rad/s], shape (n,) (zero outside the region).
        potential: Its part of P_s.
        capped: Whether ``push_max`` limited it.
    """

    push: np.ndarray
    potential: float
    capped: bool


class Region(ABC):
    """A joint-space region with a normalised distance ρ(q) (ρ < 1 inside).

    Args:
        kind: ``"external"`` or ``"internal"`` (a singular set: selects β or η and the fuzzy
            table), or ``"limit"`` (a joint limit, :class:`JointLimitRegion`).
        radius: Joint-space radius b [rad] (or [m] for prismatic joints).
        normalized: f = 1/ρ² − 1 (True) or the paper's f = 1/d² − 1/b² (False).
        label: What the region surrounds, for tables and legends (``q2 = 0``).
        sets: The singular sets it surrounds (empty for a region of one's own).

    Raises:
        InvalidParameter: A kind that is not listed, or a radius that is not > 0.
    """

    def __init__(self, kind: str, radius: float, *, normalized: bool = True, label: str,
                 sets: Sequence[SingularSet] = ()) -> None:
        if kind not in REGION_KINDS:
            raise InvalidParameter("region kind", kind, f"one of {', '.join(REGION_KINDS)}")
        if not (isinstance(radius, (int, float)) and math.isfinite(radius) and radius > 0):
            raise InvalidParameter("region radius b", radius, "a radius > 0 [rad]")
        self.kind = kind
        self.radius = float(radius)
        self.normalized = bool(normalized)
        self.scale = 1.0 if normalized else 1.0 / self.radius**2
        self.label = label
        self.sets = tuple(sets)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.kind}, {self.label}, b={self.radius:.4g})"

    # ------------------------------------------------------------------ to implement
    @abstractmethod
    def distance(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """Normalised distance ρ(q) ≥ 0 (ρ < 1 inside) and its gradient ∂ρ/∂q, shape (n,)."""

    @abstractmethod
    def with_radius(self, radius: float) -> Region:
        """The same region with radius ``radius`` (the controller's push reaches a bit further)."""

    # ------------------------------------------------------------------ derived
    def rho(self, q: np.ndarray) -> float:
        """ρ(q) alone (a subclass may make it cheaper than :meth:`distance`)."""
        return self.distance(q)[0]

    def rho_of_states(self, qs: np.ndarray) -> np.ndarray:
        """ρ of every row of ``qs`` (shape (k, n)), shape (k,); the same values as :meth:`rho`."""
        return np.array([self.rho(q) for q in qs])

    def inside(self, q: np.ndarray) -> bool:
        """Whether q lies inside the region (ρ < 1)."""
        return self.rho(q) < 1.0

    def describe(self) -> str:
        """What the region surrounds, e.g. ``q2 = 0``."""
        return self.label

    def spec(self) -> dict:
        """The region as the compiled core receives it (plain values, see :mod:`elregion.core`).

        Raises:
            InvalidParameter: A region type of one's own, which the core has no law for.
        """
        own = self._shape_spec()
        if own is None:
            raise InvalidParameter("region", type(self).__name__,
                                   "a JointRegion, ValueRegion, MeasureRegion or "
                                   "JointLimitRegion (the laws of the compiled core)")
        # Which regions may be passed through (regions.pass_through, PASSES): "interior" ones,
        # whose sets all bound no workspace; "inside" ones, whose sets bound none or bound it
        # from inside (none bounds it from outside, where the reference asks for a reach no arm
        # has).
        interior = bool(self.sets) and all(s.boundary in PASSES["interior"] for s in self.sets)
        inside = bool(self.sets) and all(s.boundary in PASSES["inside"] for s in self.sets)
        return {"kind": self.kind, "radius": self.radius, "scale": self.scale,
                "interior": interior, "inside": inside, "label": self.label, **own}

    def _shape_spec(self) -> dict | None:
        """The shape's own part of :meth:`spec` (None: a shape the core does not know)."""
        return None

    def region_function(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """Region function f(q) (≥ 0 inside) and its gradient, shape (n,)."""
        rho, grad = self.distance(q)
        rho = max(rho, 1e-12)
        return self.scale * (1.0 / rho**2 - 1.0), self.scale * (-2.0 / rho**3) * grad

    def geometry(self, q: np.ndarray, dq: np.ndarray, side: np.ndarray | None = None,
                 side_band: float = 0.0) -> RegionGeometry:
        """ρ, the push direction and the approach rate at (q, q̇).

        Args:
            q: Joint positions [rad], shape (n,).
            dq: Joint velocities [rad/s], shape (n,).
            side: The direction used at the previous sample (None: none).
            side_band: Closer than this ρ the previous side is kept (see the module docstring).
        """
        rho, grad = self.distance(q)
        if side is not None and rho < side_band and float(grad @ side) < 0.0:
            grad = -grad
        return RegionGeometry(rho, grad, -self.radius * float(grad @ dq))

    def push(self, geometry: RegionGeometry, coefficient: float, *, alpha_s: float, N: int,
             push_max: float = math.inf) -> RegionPush:
        """The push (27) of this region with coefficient β/η at a geometry from :meth:`geometry`.

        It is ∂/∂q of ``potential`` (the finite-difference tests check exactly this method),
        with its magnitude capped at ``push_max`` [rad/s].
        """
        push, potential, capped = region_push(geometry.rho, geometry.grad, self.scale,
                                              coefficient, alpha_s=alpha_s, N=N,
                                              push_max=push_max)
        return RegionPush(push, potential, capped)

    def task_band(self, robot: Robot, base: np.ndarray, samples: int = 400,
                  seed: int = 0) -> tuple[float, float] | None:
        """Smallest and largest tool distance from ``base`` [m] over configurations inside.

        For a planar robot the region's task-space image is the band between these radii
        (the exoskeleton's external region: r(b) … l1 + l2). None when too few samples fall
        inside. Samples are drawn near the region's sets (or over the joint range).
        """
        rng = np.random.default_rng(seed)
        inside = self._sample_inside(robot, rng, samples)
        if len(inside) < 10:
            return None
        d = np.array([np.linalg.norm(robot.frame_pose(q)[0] - base) for q in inside])
        return float(d.min()), float(d.max())

    def _sample_inside(self, robot: Robot, rng: np.random.Generator, count: int) -> np.ndarray:
        points = np.concatenate([s.points for s in self.sets if len(s.points)]) if any(
            len(s.points) for s in self.sets) else rng.uniform(
            robot.sample_lower, robot.sample_upper, size=(count, robot.n))
        near = points[rng.integers(0, len(points), size=count)]
        candidates = near + rng.normal(scale=self.radius / 3, size=near.shape)
        return candidates[[self.rho(q) < 1.0 for q in candidates]]
