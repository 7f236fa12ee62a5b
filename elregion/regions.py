r"""Singular regions: the one region interface of elregion.

A :class:`Region` is a neighbourhood of a joint-space set (a singular set, later also a joint
limit) described by a normalised distance ρ(q): ρ < 1 inside, ρ = 1 on the boundary, at joint
distance b (``radius`` [rad]) from the set. Its region function is f = s (1/ρ² − 1) ≥ 0 inside
(s = 1 normalised, or 1/b² for the paper's (9)/(10)), and its push (27) is the gradient of the
potential α_s (c/N) max(f, 0)^N, capped in magnitude (:func:`elregion.potentials.region_push`).
The controller, the potentials' tests, the plots and the HTML export all use these objects.

* :class:`JointRegion` — a set ``q_j = c`` (the exoskeleton's q2 = 0 and q2 = π):
  ρ = d(q_j, c)/b, so f = b²/d² − 1 = b²·(1/d² − 1/b²), the paper's (9)/(10) times b²;
* :class:`ValueRegion` — a set ``q_D = c_D`` of several joints: ρ = ‖q_D − c_D‖/b;
* :class:`MeasureRegion` — a coupled set: ρ = s_c(q)/s_b on the singularity measure, with s_b
  calibrated so that ρ = 1 at joint distance b from the set along the gradient;
* :class:`TaskSpaceRegion` — an internal region in task space (18)–(19), around the compact
  image x_r of an internal set, with radius a and transition radius a_r.

A region may be built without a singular set (``Region(kind, radius, label=...)`` in a
subclass): a user's own keep-out zone needs only :meth:`Region.distance`.

The distance to a set has a kink on it (|q_j − c|, or σ_min), so on the set measurement noise
decides which side the push points to. :meth:`Region.geometry` takes the side used at the
previous sample and, closer than ρ = ``side_band``, keeps it; like the caps, this departs from
the proof's push −∇P_s only where the arm has crossed the set within that band.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from elregion.exceptions import InvalidParameter
from elregion.potentials import check_order, region_push

if TYPE_CHECKING:
    from elregion.robot import Robot
    from elregion.singularity import SingularityMeasure, SingularityReport, SingularSet

__all__ = [
    "JointLimitRegion",
    "JointRegion",
    "MeasureRegion",
    "Region",
    "RegionGeometry",
    "RegionPush",
    "TaskSpaceRegion",
    "ValueRegion",
    "joint_limit_regions",
    "limit_bands",
    "make_regions",
    "task_regions_of",
]

REGION_KINDS = ("external", "internal", "limit")


def _wrap(d: float) -> float:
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

    def inside(self, q: np.ndarray) -> bool:
        """Whether q lies inside the region (ρ < 1)."""
        return self.rho(q) < 1.0

    def describe(self) -> str:
        """What the region surrounds, e.g. ``q2 = 0``."""
        return self.label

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


class JointRegion(Region):
    """Region around a set ``q_j = c``: ρ = d(q_j, c)/b with the wrapped angular distance d.

    With ``normalized=False`` the region function is exactly the paper's (9)/(10):
    f = 1/d² − 1/b². At d = 0 exactly the push direction is +q_j (a fixed, documented choice).

    Args:
        joint: Index j of the joint.
        value: c [rad].
        n: Number of joints.
        revolute: Whether the joint is revolute (its distance is wrapped to (−π, π]).
        kind, radius, normalized, label, sets: As :class:`Region`.
    """

    def __init__(self, joint: int, value: float, n: int, *, kind: str, radius: float,
                 revolute: bool = True, normalized: bool = True, label: str | None = None,
                 sets: Sequence[SingularSet] = ()) -> None:
        super().__init__(kind, radius, normalized=normalized,
                         label=label or f"q{joint + 1} = {value:.4g}", sets=sets)
        if not 0 <= joint < n:
            raise InvalidParameter("region joint", joint, f"an index in [0, {n})")
        self.joint = int(joint)
        self.value = float(value)
        self.revolute = bool(revolute)
        self.n = int(n)

    @classmethod
    def of_set(cls, singular_set: SingularSet, radius: float, *, revolute: bool,
               normalized: bool = True) -> JointRegion:
        """The region of a singular set ``q_j = c`` found by discovery."""
        if singular_set.values is None or len(singular_set.joints) != 1:
            raise InvalidParameter("singular set", singular_set.describe(), "a set q_j = c")
        return cls(singular_set.joints[0], float(next(iter(singular_set.values.values()))),
                   len(singular_set.q), kind=singular_set.kind, radius=radius,
                   revolute=revolute, normalized=normalized, label=singular_set.describe(),
                   sets=(singular_set,))

    def with_radius(self, radius: float) -> JointRegion:
        """The same set with another radius."""
        return JointRegion(self.joint, self.value, self.n, kind=self.kind, radius=radius,
                           revolute=self.revolute, normalized=self.normalized, label=self.label,
                           sets=self.sets)

    def _offset(self, q: np.ndarray) -> float:
        d = float(q[self.joint]) - self.value
        return _wrap(d) if self.revolute else d

    def rho(self, q: np.ndarray) -> float:
        """ρ = |q_j − c|/b alone."""
        return abs(self._offset(q)) / self.radius

    def distance(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """ρ = |q_j − c|/b (wrapped for revolute joints) and ∂ρ/∂q."""
        d = self._offset(q)
        grad = np.zeros(self.n)
        grad[self.joint] = (1.0 if d >= 0 else -1.0) / self.radius
        return abs(d) / self.radius, grad

    def _sample_inside(self, robot: Robot, rng: np.random.Generator, count: int) -> np.ndarray:
        pts = rng.uniform(robot.sample_lower, robot.sample_upper, size=(count, robot.n))
        # The band's edges are reached at the region's boundary and on the set itself.
        offsets = np.concatenate([[-0.999, 0.0, 0.999], rng.uniform(-1, 1, size=count - 3)])
        pts[:, self.joint] = self.value + self.radius * offsets[:count]
        return pts


class JointLimitRegion(Region):
    """The band next to a joint limit: ρ = (q_j − lower)/b, or (upper − q_j)/b.

    The controller pushes from a joint's limits as from a singular set (a barrier that grows
    towards the limit, capped), so the arm does not lean on its stops; the plant's hard stops
    (``plant.joint_limits``) are the last resort. Inside the range ρ > 0; beyond the limit ρ is
    0 and the push keeps its direction, back into the range.

    Args:
        joint: Index j of the joint.
        bound: The limit [rad or m].
        upper: Whether it is the upper limit (else the lower).
        n: Number of joints.
        radius: Width b of the band [rad or m].
        names: Joint names, for the label.
    """

    def __init__(self, joint: int, bound: float, upper: bool, n: int, *, radius: float,
                 names: Sequence[str] | None = None) -> None:
        name = names[joint] if names else f"q{joint + 1}"
        super().__init__("limit", radius, label=f"{name} {'upper' if upper else 'lower'} "
                         f"limit {bound:.4g}")
        self.joint, self.bound, self.upper, self.n = int(joint), float(bound), bool(upper), n

    def with_radius(self, radius: float) -> JointLimitRegion:
        """The same limit with another band width."""
        region = JointLimitRegion(self.joint, self.bound, self.upper, self.n, radius=radius)
        region.label = self.label
        return region

    def rho(self, q: np.ndarray) -> float:
        """Distance to the limit over b (0 beyond it)."""
        gap = self.bound - float(q[self.joint]) if self.upper else float(q[self.joint]) - \
            self.bound
        return max(gap, 0.0) / self.radius

    def distance(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """ρ and ∂ρ/∂q (towards the inside of the range)."""
        grad = np.zeros(self.n)
        grad[self.joint] = (-1.0 if self.upper else 1.0) / self.radius
        return self.rho(q), grad


def limit_bands(robot: Robot, band: float) -> np.ndarray:
    """Per joint, the width of the band at each of its limits [rad or m]; 0 for no stop.

    ``band``, narrowed to a quarter of the joint's range so that the two bands of a short range
    leave its middle free; 0 for a joint without finite limits, one that turns (a revolute
    range of a full turn or more) and one held by equal limits.
    """
    widths = np.zeros(robot.n)
    for j in range(robot.n):
        lo, hi = float(robot.lower[j]), float(robot.upper[j])
        if not (np.isfinite(lo) and np.isfinite(hi)) or hi <= lo:
            continue
        if robot.revolute[j] and hi - lo >= 2 * np.pi - 1e-6:
            continue  # a joint that turns (a continuous joint read as ±π) has no stop
        widths[j] = min(float(band), 0.25 * (hi - lo))
    return widths


def joint_limit_regions(robot: Robot, band: float) -> list[JointLimitRegion]:
    """A region at each limit of each joint that has stops, of width :func:`limit_bands`."""
    regions = []
    for j, width in enumerate(limit_bands(robot, band)):
        if width <= 0:
            continue
        for bound, upper in ((float(robot.lower[j]), False), (float(robot.upper[j]), True)):
            regions.append(JointLimitRegion(j, bound, upper, robot.n, radius=width,
                                            names=robot.joint_names))
    return regions


class ValueRegion(Region):
    """Region around a set ``q_D = c_D`` of several joints: ρ = ‖q_D − c_D‖/b.

    The joint-space distance to such a set is exact (a planar 3R arm's stretched set
    {q2 = 0, q3 = 0}); angles are wrapped.

    Args:
        joints: Indices D of the joints.
        values: c_D [rad], one per joint of D.
        n: Number of joints.
        revolute: Mask (n,) of revolute joints.
        kind, radius, normalized, label, sets: As :class:`Region`.
    """

    def __init__(self, joints: Sequence[int] | np.ndarray, values: Sequence[float] | np.ndarray,
                 n: int, *, kind: str,
                 radius: float, revolute: np.ndarray, normalized: bool = True,
                 label: str | None = None, sets: Sequence[SingularSet] = ()) -> None:
        joint_list = [int(j) for j in joints]
        super().__init__(kind, radius, normalized=normalized, label=label or ", ".join(
            f"q{j + 1} = {v:.4g}" for j, v in zip(joint_list, values)), sets=sets)
        if not joint_list or len(joint_list) != len(values) or not all(
                0 <= j < n for j in joint_list):
            raise InvalidParameter("region joints", joint_list,
                                   f"joint indices in [0, {n}), one per value")
        self.joints = np.array(joint_list, dtype=np.intp)
        self.values = np.asarray(values, dtype=float)
        self._revolute_all = np.asarray(revolute, dtype=bool)
        self.revolute = self._revolute_all[self.joints]
        self.n = int(n)

    @classmethod
    def of_set(cls, singular_set: SingularSet, radius: float, *, revolute: np.ndarray,
               normalized: bool = True) -> ValueRegion:
        """The region of a singular set ``q_D = c_D`` found by discovery."""
        if singular_set.values is None:
            raise InvalidParameter("singular set", singular_set.describe(), "a set q_D = c_D")
        return cls(singular_set.joints, list(singular_set.values.values()),
                   len(singular_set.q), kind=singular_set.kind, radius=radius,
                   revolute=revolute, normalized=normalized, label=singular_set.describe(),
                   sets=(singular_set,))

    def with_radius(self, radius: float) -> ValueRegion:
        """The same set with another radius."""
        return ValueRegion(self.joints, self.values, self.n, kind=self.kind, radius=radius,
                           revolute=self._revolute_all, normalized=self.normalized,
                           label=self.label, sets=self.sets)

    def _offset(self, q: np.ndarray) -> np.ndarray:
        d = q[self.joints] - self.values
        return np.where(self.revolute, (d + np.pi) % (2 * np.pi) - np.pi, d)

    def rho(self, q: np.ndarray) -> float:
        """ρ = ‖q_D − c_D‖/b alone."""
        d = self._offset(q)
        return math.sqrt(float(d @ d)) / self.radius

    def distance(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """ρ and ∂ρ/∂q (along q_D − c_D; +q_D at the set itself, a fixed choice)."""
        d = self._offset(q)
        norm = math.sqrt(float(d @ d))
        grad = np.zeros(self.n)
        if norm > 1e-15:
            grad[self.joints] = d / (norm * self.radius)
        else:
            grad[self.joints[0]] = 1.0 / self.radius
        return norm / self.radius, grad


class MeasureRegion(Region):
    """Region around coupled sets: ρ = s_c(q)/s_b on the singularity measure.

    s_c is the singularity measure with the factors of the robot's ``q_j = c`` sets divided out
    when the measure is |det J| (a product: |det J| vanishes on q_j = c for every other joint, so
    it carries a factor |2 sin((q_j − c)/2)|), so that this region does not also light up around
    those sets. s_b = s_c(q* + b n̂) with n̂ the unit gradient at the set: ρ = 1 at joint distance
    b. Every coupled set shares the one measure, so they share one region, as large as the
    largest calibration among them; its kind is external if any of them is.

    Args:
        sets: The coupled sets (at least one; the first gives the kind).
        radius: b [rad].
        measure: The robot's singularity measure.
        joint_factors: ``(j, c)`` of the robot's single-joint sets, divided out of |det J|.
        normalized: As :class:`Region`.
    """

    def __init__(self, sets: Sequence[SingularSet], radius: float, measure: SingularityMeasure,
                 joint_factors: tuple[tuple[int, float], ...] = (), *,
                 normalized: bool = True) -> None:
        if not sets:
            raise InvalidParameter("coupled sets", [], "at least one singular set")
        kind = "external" if any(s.kind == "external" for s in sets) else "internal"
        super().__init__(kind, radius, normalized=normalized,
                         label=" | ".join(s.describe() for s in sets), sets=sets)
        self.measure = measure
        self.factors = joint_factors if measure.kind == "abs_det" else ()
        s_b = []
        for member in self.sets:
            _, g = self._deflated(member.q)
            norm = float(np.linalg.norm(g))
            if norm < 1e-12:
                continue
            s_b.append(self._deflated(member.q + self.radius * g / norm)[0])
        if not s_b:
            raise InvalidParameter("singular set", self.label, "a set where ∇s ≠ 0")
        self.s_b = max(max(s_b), 1e-12)

    def __repr__(self) -> str:
        return (f"MeasureRegion({self.kind}, {self.label}, b={self.radius:.4g} rad, "
                f"s_b={self.s_b:.4g})")

    def with_radius(self, radius: float) -> MeasureRegion:
        """The same sets with another radius (s_b calibrated again)."""
        return MeasureRegion(self.sets, radius, self.measure, self.factors,
                             normalized=self.normalized)

    def _deflated(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        # s_c is smooth across q_j = c but 0/0 on it: evaluate a hair beside the set there.
        shifted = None
        for j, c in self.factors:
            d = _wrap(float(q[j]) - c)
            if abs(d) < 1e-6:
                shifted = q.copy() if shifted is None else shifted
                shifted[j] = c + (1e-6 if d >= 0 else -1e-6)
        q = q if shifted is None else shifted
        s, g = self.measure.value_and_gradient(q)
        for j, c in self.factors:
            h = abs(2.0 * np.sin(0.5 * (q[j] - c)))
            dh = np.sign(np.sin(0.5 * (q[j] - c))) * np.cos(0.5 * (q[j] - c))
            s_new = s / h
            g = g / h
            g[j] -= s_new * dh / h
            s = s_new
        return s, g

    def distance(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """ρ = s_c(q)/s_b and ∂ρ/∂q."""
        s, g = self._deflated(q)
        return s / self.s_b, g / self.s_b

    def rho(self, q: np.ndarray) -> float:
        """ρ = s_c(q)/s_b without its gradient."""
        s = self.measure.value(q)
        for j, c in self.factors:
            h = abs(2.0 * np.sin(0.5 * (q[j] - c)))
            if h < 1e-6:
                return self.distance(q)[0]
            s /= h
        return s / self.s_b


def make_regions(robot: Robot, report: SingularityReport, *, b_external: float,
                 b_internal: float, normalized: bool = True) -> list[Region]:
    """One joint-space region per singular set of ``report`` (one for all coupled sets).

    Args:
        robot: The robot of the report.
        report: Output of :func:`elregion.discovery.find_singular_sets`.
        b_external: Radius b_E [rad] of regions around external sets.
        b_internal: Radius b_I [rad] of regions around internal sets.
        normalized: f = 1/ρ² − 1 (True) or the paper's unnormalised 1/d² − 1/b² (False).
    """
    from elregion.singularity import SingularityMeasure

    factors = tuple(
        (s.joints[0], float(next(iter(s.values.values()))))
        for s in report.sets
        if s.values is not None and len(s.joints) == 1
    )
    regions: list[Region] = []
    for s in report.sets:
        b = b_external if s.kind == "external" else b_internal
        if s.values is not None and len(s.joints) == 1:
            regions.append(JointRegion.of_set(s, b, revolute=bool(robot.revolute[s.joints[0]]),
                                              normalized=normalized))
        elif s.values is not None:
            regions.append(ValueRegion.of_set(s, b, revolute=robot.revolute,
                                              normalized=normalized))
    coupled = sorted((s for s in report.sets if s.values is None),
                     key=lambda s: s.kind != "external")
    if coupled:
        b = b_external if coupled[0].kind == "external" else b_internal
        regions.append(MeasureRegion(coupled, b, SingularityMeasure(robot, report.measure),
                                     factors, normalized=normalized))
    return regions


@dataclass(frozen=True)
class TaskSpaceRegion:
    """An internal task-space singular region (18)–(19) around x_r.

    Attributes:
        center: Reference point x_r [m] along the task's translation axes, shape (mp,).
        a: Radius of the region [m] (tracking is off inside it).
        a_r: Radius of the transition region [m], a_r > a.
        Ni: Even order of the region functions.
        label: What it surrounds, for legends.
    """

    center: np.ndarray
    a: float
    a_r: float
    Ni: int = 2
    label: str = "internal task region"

    kind = "internal"

    def __post_init__(self) -> None:
        if not (0 < self.a < self.a_r):
            raise InvalidParameter("task region radii", (self.a, self.a_r), "0 < a < a_r [m]")
        check_order(self.Ni)

    @property
    def radius(self) -> float:
        """Radius a [m]."""
        return self.a

    @property
    def c(self) -> float:
        """(a^Ni − a_r^Ni)/a_r^Ni: the value of f_IR on the internal region's boundary."""
        return (self.a**self.Ni - self.a_r**self.Ni) / self.a_r**self.Ni

    def rho(self, x_pos: np.ndarray) -> float:
        """Normalised distance ‖x − x_r‖/a_r of a task position [m] (< 1 in the transition)."""
        d = np.asarray(x_pos, dtype=float) - self.center
        return math.sqrt(float(d @ d)) / self.a_r

    def describe(self) -> str:
        """What the region surrounds."""
        return self.label


def task_regions_of(report: SingularityReport, *, margin: float, transition: float,
                    Ni: int = 2) -> list[TaskSpaceRegion]:
    """Internal task-space regions (18)–(19) of the internal sets with a compact image.

    Args:
        report: The robot's singular sets.
        margin: Radius a of a region beyond the set's image [m].
        transition: Width a_r − a of the transition region [m].
        Ni: Even order of the region functions.
    """
    shapes = []
    for s in report.sets:
        if s.kind == "internal" and s.task_region is not None:
            a = s.task_region.radius + margin
            shapes.append(TaskSpaceRegion(center=s.task_region.center, a=a, a_r=a + transition,
                                          Ni=Ni, label=s.describe()))
    return shapes
