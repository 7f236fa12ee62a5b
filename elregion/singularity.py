"""Singular configurations found from the task Jacobian, for any robot.

* :class:`SingularityMeasure` — s(q) = |det J| (square J) or σ_min(J) (or the manipulability
  Π σ_i), with its analytic gradient from the kinematic Hessian:
  ∂σ_i/∂q_k = u_iᵀ (∂J/∂q_k) v_i.
* :func:`find_singular_sets` — sample the joint space within its limits, descend s to its zeros,
  find which joints each zero depends on, cluster, and classify every set as external (outer
  workspace boundary) or internal (inner boundary or interior), DESIGN.md §3.
* :class:`JointRegion`, :class:`MeasureRegion` — the joint-space singular region of one set: a
  normalised distance ρ(q) (ρ < 1 inside, ρ = 1 on the boundary, radius b [rad]) and the region
  function f(q) = 1/ρ² − 1 ≥ 0 inside. For a set ``q_j = c`` (the exoskeleton's q2 = 0 and
  q2 = π), ρ = d(q_j, c)/b, so f = b²/d² − 1 = b²·(1/d² − 1/b²): the paper's (9)/(10) times b²
  (the ``paper`` scaling gives exactly (9)/(10)). Any other set uses ρ = s_c(q)/s_b with s_b
  calibrated so that ρ = 1 at joint-space distance b from the set along the gradient.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from elregion.exceptions import InvalidParameter
from elregion.robot import Robot

__all__ = [
    "JointRegion",
    "MeasureRegion",
    "ValueRegion",
    "SingularSet",
    "SingularityMeasure",
    "SingularityReport",
    "TaskRegion",
    "find_singular_sets",
    "make_regions",
    "wrap_angle",
]

MEASURES = ("abs_det", "sigma_min", "manipulability")


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Angle(s) wrapped to (−π, π]."""
    w = np.mod(np.asarray(a, dtype=float) + np.pi, 2 * np.pi) - np.pi
    w = np.where(w <= -np.pi + 1e-12, np.pi, w)
    return float(w) if np.ndim(w) == 0 else w


class SingularityMeasure:
    """Scalar measure s(q) ≥ 0 of how far J(q) is from losing rank, and its gradient.

    Args:
        robot: The robot (its task Jacobian J is m × n).
        kind: ``"abs_det"`` (|det J|, square J only), ``"sigma_min"`` (smallest singular value) or
            ``"manipulability"`` (Π σ_i = sqrt(det J Jᵀ), smooth where singular values cross).
            Default: ``abs_det`` for square J, ``sigma_min`` otherwise.
    """

    def __init__(self, robot: Robot, kind: str | None = None) -> None:
        m, n = robot.task.dim, robot.n
        if m > n:
            raise InvalidParameter(
                "task", robot.task.axes, f"at most {n} task coordinates for {n} joints"
            )
        if kind is None:
            kind = "abs_det" if m == n else "sigma_min"
        if kind not in MEASURES:
            raise InvalidParameter("measure", kind, f"one of {MEASURES}")
        if kind == "abs_det" and m != n:
            raise InvalidParameter(
                "measure", kind, "'sigma_min' or 'manipulability' (J is not square)"
            )
        self.robot = robot
        self.kind = kind

    def __repr__(self) -> str:
        return f"SingularityMeasure({self.kind!r}, robot={self.robot.name!r})"

    def value(self, q: np.ndarray) -> float:
        """s(q)."""
        return self.of_jacobian(self.robot.jacobian(q))

    def of_jacobian(self, J: np.ndarray) -> float:
        """S of a task Jacobian already computed, shape (m, n)."""
        if J.shape[0] == 2:  # closed forms for planar tasks (logged at every sample)
            if self.kind == "abs_det" and J.shape[1] == 2:
                return abs(float(J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]))
            JJt = J @ J.T
            a, b, c = float(JJt[0, 0]), float(JJt[0, 1]), float(JJt[1, 1])
            half = 0.5 * (a - c)
            root = math.sqrt(half * half + b * b)
            lo, hi = max(0.5 * (a + c) - root, 0.0), 0.5 * (a + c) + root
            return math.sqrt(lo) if self.kind == "sigma_min" else math.sqrt(lo * hi)
        sv = np.linalg.svd(J, compute_uv=False)
        return self._from_singular_values(sv)

    def _from_singular_values(self, sv: np.ndarray) -> float:
        if self.kind == "sigma_min":
            return float(sv[-1])
        return float(np.prod(sv))

    def value_and_gradient(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """s(q) and ∂s/∂q, shape (n,).

        The gradient of each singular value is uᵢᵀ (∂J/∂q_k) vᵢ; the product rule gives that of
        |det J| = Π σᵢ. At an exact zero the gradient is one-sided (s is like |distance|).
        """
        J, Hs = self.robot.jacobian_and_hessian(q)
        U, sv, Vt = np.linalg.svd(J, full_matrices=False)
        # dsv[i, k] = u_i^T H[:, :, k] v_i
        dsv = np.einsum("ri,rjk,ij->ik", U, Hs, Vt)
        if self.kind == "sigma_min":
            return float(sv[-1]), dsv[-1]
        m = len(sv)
        others = np.array([np.prod(np.delete(sv, i)) for i in range(m)])
        return float(np.prod(sv)), others @ dsv


# ----------------------------------------------------------------------------- sets and report
@dataclass(frozen=True)
class TaskRegion:
    """Task-space singular region of an internal set (paper (18)–(19)).

    Attributes:
        center: Reference point x_r [m] in task coordinates (position rows), shape (mp,).
        radius: Radius a [m] of the set's image around x_r.
    """

    center: np.ndarray
    radius: float


@dataclass(frozen=True)
class SingularSet:
    """One singular set of a robot.

    Attributes:
        kind: ``"external"`` (outer workspace boundary) or ``"internal"``.
        boundary: ``"outer"``, ``"inner"`` or ``"none"`` (interior).
        joints: Indices of the joints the set depends on.
        joint_names: Their names.
        values: ``{joint name: value [rad]}`` when the set is ``q_D = c_D`` for those joints alone
            (angles wrapped to (−π, π]), else ``None``.
        q: A representative configuration on the set [rad], shape (n,).
        task_point: Tool position at ``q`` along the task's translation axes [m].
        task_region: Compact task-space image of an internal set (None for external sets and for
            sets whose image spreads over the workspace).
        points: Configurations on the set found by the search, shape (k, n).
        limit_gap: How far the set lies outside the joint limits [rad or m]: 0 if it is
            reachable; a set up to the search margin outside is still reported, since its region
            reaches inside the limits (e.g. the Panda's joint 4 = 0, 0.07 rad above its limit).
    """

    kind: str
    boundary: str
    joints: tuple[int, ...]
    joint_names: tuple[str, ...]
    values: dict[str, float] | None
    q: np.ndarray
    task_point: np.ndarray
    task_region: TaskRegion | None = None
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    limit_gap: float = 0.0

    def describe(self) -> str:
        """A short human-readable description, e.g. ``q2 = 0`` or ``coupled(j2, j3, j4)``."""
        if self.values is not None:
            return ", ".join(f"{k} = {_angle_text(v)}" for k, v in self.values.items())
        return f"coupled({', '.join(self.joint_names)})"


def _angle_text(v: float) -> str:
    for mult, text in ((1.0, "π"), (0.5, "π/2"), (-0.5, "-π/2")):
        if abs(v - mult * np.pi) < 1e-6:
            return text
    return "0" if abs(v) < 1e-9 else f"{v:.4g}"


@dataclass(frozen=True)
class SingularityReport:
    """What :func:`find_singular_sets` found.

    Attributes:
        robot: Robot name.
        frame: Task frame.
        task_axes: Task coordinate names.
        measure: The measure's kind.
        sets: The singular sets, external first.
        samples: Number of start points of the search.
        converged: Number of starts that reached a zero of s.
    """

    robot: str
    frame: str
    task_axes: tuple[str, ...]
    measure: str
    sets: tuple[SingularSet, ...]
    samples: int
    converged: int

    def to_json(self) -> dict:
        """The JSON object of ``elregion singularities --json``."""
        return {
            "robot": self.robot,
            "frame": self.frame,
            "task_axes": list(self.task_axes),
            "measure": self.measure,
            "sets": [
                {
                    "kind": s.kind,
                    "boundary": s.boundary,
                    "joints": list(s.joint_names),
                    "values": None if s.values is None else dict(s.values),
                    "q": [float(v) for v in s.q],
                    "task_point": [float(v) for v in s.task_point],
                    "outside_limits_by": float(s.limit_gap),
                    "task_region": None
                    if s.task_region is None
                    else {
                        "center": [float(v) for v in s.task_region.center],
                        "radius": float(s.task_region.radius),
                    },
                }
                for s in self.sets
            ],
        }

    def table(self) -> str:
        """A readable table: set, kind, joints, values, task-space point."""
        rows = [("set", "kind", "boundary", "joints", "values", "task point [m]", "limits")]
        for i, s in enumerate(self.sets, start=1):
            rows.append(
                (
                    str(i),
                    s.kind,
                    s.boundary,
                    ", ".join(s.joint_names),
                    s.describe() if s.values is not None else "-",
                    "(" + ", ".join(f"{v:+.3f}" for v in s.task_point) + ")",
                    "inside" if s.limit_gap == 0 else f"outside by {s.limit_gap:.3g}",
                )
            )
        widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
        lines = ["  ".join(cell.ljust(w) for cell, w in zip(r, widths)).rstrip() for r in rows]
        head = (
            f"{self.robot}: frame {self.frame}, task ({', '.join(self.task_axes)}), "
            f"measure {self.measure}; {len(self.sets)} singular set(s) from {self.samples} starts "
            f"({self.converged} reached a zero)"
        )
        return "\n".join([head, lines[0], "  ".join("-" * w for w in widths), *lines[1:]])


# ----------------------------------------------------------------------------- discovery
def _descend(
    measure: SingularityMeasure, q: np.ndarray, lo: np.ndarray, hi: np.ndarray, tol: float,
) -> tuple[np.ndarray, float]:
    """Minimise s(q)² within the bounds (L-BFGS-B with the analytic gradient); return q and s.

    A plain Newton root search on s stalls at the local minima s > 0 that redundant robots have
    in plenty (a Panda's position task); a bounded quasi-Newton descent of s² does not.
    """
    from scipy.optimize import minimize

    def objective(x: np.ndarray) -> tuple[float, np.ndarray]:
        value, grad = measure.value_and_gradient(x)
        return value * value, 2.0 * value * grad

    # Joints that turn fully (lo = −π, hi = π) are left unbounded: a set at ±π is then reached
    # from both sides, and the result is wrapped back.
    full = measure.robot.revolute & (hi - lo >= 2 * np.pi - 1e-9)
    bounds = [(None, None) if f else (a, b) for f, a, b in zip(full, lo, hi)]
    res = minimize(
        objective, q, jac=True, method="L-BFGS-B", bounds=bounds,
        options={"maxiter": 200, "ftol": 1e-30, "gtol": 1e-16},
    )
    q_min = np.where(full, wrap_angle(res.x), res.x)
    return q_min, measure.value(q_min)


def _normal_space(
    measure: SingularityMeasure, q: np.ndarray, rng: np.random.Generator, eps: float = 1e-5,
) -> np.ndarray:
    """Orthonormal basis (n, c) of the normal space of the singular set at q (c = codimension).

    Near a corank-1 set, s ≈ ‖A δ‖ for an offset δ, so the gradient at q + δ lies in the row space
    of A, the set's normal space; gradients at offsets in random directions span it.
    """
    n = len(q)
    grads = []
    for _ in range(3 * n):
        r = rng.normal(size=n)
        g = measure.value_and_gradient(q + eps * r / np.linalg.norm(r))[1]
        norm = np.linalg.norm(g)
        if norm > 0:
            grads.append(g / norm)
    if not grads:
        return np.zeros((n, 0))
    _, sv, vt = np.linalg.svd(np.array(grads), full_matrices=False)
    rank = int(np.sum(sv > 0.05 * sv[0]))
    return vt[:rank].T


def _classify(robot: Robot, q: np.ndarray) -> tuple[str, str]:
    """External/internal and outer/inner/none from the second-order (fold) test of DESIGN.md §3.

    At a singular q* with lost task direction u, the tool moves to second order only along the
    kernel K of J. If the quadratic form Kᵀ H_u K (H_u = Σ_r u_r ∂²x_r/∂q²) is semidefinite,
    every small perturbation moves the tool to one side of the set: a workspace boundary. With u
    pointing away from the base, a negative form means reach is locally maximal (outer boundary,
    external); a positive form an inner boundary; an indefinite form an interior set (internal).
    A lost direction without a translation part (orientation only) is never a reach boundary.
    """
    J, Hs = robot.jacobian_and_hessian(q)
    U, _, Vt = np.linalg.svd(J, full_matrices=True)
    m = J.shape[0]
    u = U[:, m - 1]
    kernel = Vt[m - 1 :].T  # n × (n − m + 1)
    Hu = np.einsum("r,rjk->jk", u, Hs)
    Hu = 0.5 * (Hu + Hu.T)
    eig = np.linalg.eigvalsh(kernel.T @ Hu @ kernel)
    # Curvatures below this are zero: the set is then degenerate (not a fold), as at a wrist
    # singularity, where the lost direction is reached by a bilinear, two-sided motion.
    tol = 1e-6 * (1.0 + float(np.linalg.norm(Hu, 2)))
    pos_rows = robot.task.position_rows
    u_p = robot.task.selection[pos_rows, :3].T @ u[pos_rows]  # translation part, world frame
    outward = float(u_p @ (robot.frame_pose(q)[0] - robot.base_point()))
    if np.linalg.norm(u_p) < 0.2 or abs(outward) < 1e-9:
        return "internal", "none"
    if outward < 0:
        eig = -eig
    if np.all(eig <= tol) and eig.min() < -tol:
        return "external", "outer"
    if np.all(eig >= -tol) and eig.max() > tol:
        return "internal", "inner"
    return "internal", "none"


def _wrapped_diff(a: np.ndarray, b: np.ndarray, revolute: np.ndarray) -> np.ndarray:
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    return np.where(revolute, wrap_angle(d), d)


def _search_bounds(robot: Robot, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Descent bounds: the sampling range, widened by ``margin`` where it is not a full turn.

    A set just outside the joint limits still puts its region (radius b) inside them: a Panda's
    stretched elbow lies just beyond its q4 limit.
    """
    lo, hi = robot.sample_lower.copy(), robot.sample_upper.copy()
    full_turn = robot.revolute & (hi - lo >= 2 * np.pi - 1e-9)
    lo = np.where(full_turn, lo, lo - margin)
    hi = np.where(full_turn, hi, hi + margin)
    return lo, hi


def find_singular_sets(
    robot: Robot,
    *,
    measure: str | None = None,
    samples: int | None = None,
    seed: int = 0,
    margin: float = 0.3,
    task_region_spread: float = 0.35,
) -> SingularityReport:
    """Find and classify the singular sets of ``robot`` within (or just outside) its limits.

    Args:
        robot: The robot and its task.
        measure: Singularity measure kind (see :class:`SingularityMeasure`).
        samples: Number of random start configurations (default 48 per joint, at least 64).
        seed: Seed of the start configurations.
        margin: How far beyond a joint's limits [rad or m] a set is still reported.
        task_region_spread: An internal set gets a task-space region only if its image lies within
            this fraction of the robot's reach around its centre.

    Returns:
        The report, external sets first, then internal sets.
    """
    robot.require_task_rank()
    meas = SingularityMeasure(robot, measure)
    n = robot.n
    samples = samples or max(64, 48 * n)
    if samples < 1:
        raise InvalidParameter("samples", samples, "a positive number of start configurations")
    rng = np.random.default_rng(seed)
    starts = rng.uniform(robot.sample_lower, robot.sample_upper, size=(samples, n))
    typical = float(np.median([meas.value(q) for q in starts[: min(32, samples)]]))
    tol = 1e-9 * max(typical, 1e-12)
    verify_tol = 1e-6 * max(typical, 1e-12)
    lo, hi = _search_bounds(robot, margin)

    found = []
    for q0 in starts:
        q, s = _descend(meas, q0, lo, hi, tol)
        if s < tol:
            found.append(q)

    # 1) Sets of the form q_D = c_D: the normal space is spanned by the axes of the joints D, and
    #    s stays zero whatever the other joints do.
    value_sets: list[dict] = []
    rest: list[tuple[np.ndarray, tuple[int, ...]]] = []
    for q in found:
        on = next((vs for vs in value_sets if _on_value_set(vs, q, robot.revolute)), None)
        if on is not None:
            on["points"].append(q)
            continue
        normal = _normal_space(meas, q, rng)
        weight = np.linalg.norm(normal, axis=1)  # ‖P_N e_j‖
        dep = tuple(int(j) for j in np.flatnonzero(weight > 0.1))
        aligned = len(dep) == normal.shape[1] and np.all(weight[list(dep)] > 0.99)
        if dep and aligned and _is_value_set(meas, robot, q, dep, rng, verify_tol):
            value_sets.append({"joints": dep, "q": q, "points": [q]})
        else:
            rest.append((q, dep))

    # 2) The other zeros belong to coupled sets, grouped by dependent joints and kind.
    groups: list[dict] = []
    for q, dep in rest:
        if any(_on_value_set(vs, q, robot.revolute) for vs in value_sets):
            continue
        kind, boundary = _classify(robot, q)
        for g in groups:
            if g["kind"] == kind and set(g["joints"]) & set(dep):
                g["points"].append(q)
                g["joints"] = tuple(sorted(set(g["joints"]) | set(dep)))
                break
        else:
            groups.append({"joints": dep, "points": [q], "kind": kind, "boundary": boundary})

    # Values of each q_D = c_D set; clusters that meet once refined are one set.
    refined: list[tuple[list[int], np.ndarray]] = []
    for vs in value_sets:
        joints = list(vs["joints"])
        c = np.array([np.median([p[j] for p in vs["points"]]) for j in joints])
        c = np.where(robot.revolute[joints], wrap_angle(np.vectorize(_snap)(c)), c)
        same = any(
            j2 == joints
            and np.all(np.abs(_wrapped_diff(c2, c, robot.revolute[joints])) < 0.02)
            for j2, c2 in refined
        )
        if not same:
            refined.append((joints, c))

    reach = _reach(robot, rng)
    sets: list[SingularSet] = []
    for joints, c in refined:
        values = {robot.joint_names[j]: float(v) for j, v in zip(joints, c)}
        on_set = _points_on_value_set(robot, joints, c, rng)
        q_rep, kind, boundary = _representative(robot, on_set)
        sets.append(_make_set(robot, kind, boundary, tuple(joints), values, q_rep, on_set, reach,
                              task_region_spread))
    for g in groups:
        pts = np.array(g["points"])
        q_rep, _, _ = _representative(robot, pts)
        sets.append(_make_set(robot, g["kind"], g["boundary"], g["joints"], None, q_rep, pts,
                              reach, task_region_spread))
    sets.sort(key=lambda s: (s.kind != "external", s.values is None, s.joints,
                             tuple((s.values or {}).values())))
    return SingularityReport(
        robot=robot.name,
        frame=robot.frame,
        task_axes=robot.task.axes,
        measure=meas.kind,
        sets=tuple(sets),
        samples=samples,
        converged=len(found),
    )


def _representative(robot: Robot, points: np.ndarray) -> tuple[np.ndarray, str, str]:
    """A configuration of the set away from other sets, and the set's kind by majority.

    The first point is the one nearest to q_home among those whose second-smallest singular value
    is at least half the best (corank exactly one there, so the fold test applies); the kind is
    the majority over the five best-conditioned points.
    """
    m = robot.task.dim
    second = np.array(
        [np.linalg.svd(robot.jacobian(p), compute_uv=False)[m - 2] if m > 1 else 1.0
         for p in points]
    )
    best = np.argsort(-second)[:5]
    good = np.flatnonzero(second >= 0.5 * second.max())
    dist = np.linalg.norm(_wrapped_diff(points[good], robot.q_home, robot.revolute), axis=1)
    q_rep = points[good[int(np.argmin(dist))]].copy()
    votes = [_classify(robot, points[i]) for i in best]
    kind, boundary = max(set(votes), key=votes.count)
    return q_rep, kind, boundary


def _snap(c: float) -> float:
    """Snap an angle found numerically to a nearby multiple of π/2 (values like 0 or π)."""
    k = round(c / (np.pi / 2))
    return k * np.pi / 2 if abs(c - k * np.pi / 2) < 1e-6 else c


def _on_value_set(vs: dict, q: np.ndarray, revolute: np.ndarray) -> bool:
    joints = list(vs["joints"])
    d = _wrapped_diff(q[joints], vs["q"][joints], revolute[joints])
    return bool(np.all(np.abs(d) < 0.02))


def _is_value_set(
    meas: SingularityMeasure, robot: Robot, q: np.ndarray, joints: tuple[int, ...],
    rng: np.random.Generator, tol: float, trials: int = 8,
) -> bool:
    """True if s stays zero when every joint outside ``joints`` is moved at random."""
    for _ in range(trials):
        q2 = rng.uniform(robot.sample_lower, robot.sample_upper)
        q2[list(joints)] = q[list(joints)]
        if meas.value(q2) > tol:
            return False
    return True


def _points_on_value_set(
    robot: Robot, joints: list[int], values: np.ndarray, rng: np.random.Generator,
    count: int = 96,
) -> np.ndarray:
    """Configurations on the set q_D = c_D: the home posture first, then random ones."""
    pts = rng.uniform(robot.sample_lower, robot.sample_upper, size=(count, robot.n))
    pts[0] = robot.q_home
    pts[:, joints] = values
    return pts


def _reach(robot: Robot, rng: np.random.Generator, count: int = 64) -> float:
    pts = rng.uniform(robot.sample_lower, robot.sample_upper, size=(count, robot.n))
    base = robot.base_point()
    return max(float(np.linalg.norm(robot.frame_pose(q)[0] - base)) for q in pts)


def _make_set(
    robot: Robot, kind: str, boundary: str, joints: tuple[int, ...], values: dict | None,
    q_rep: np.ndarray, points: np.ndarray, reach: float, spread: float,
) -> SingularSet:
    S = robot.task.position_axes
    task_point = S @ robot.frame_pose(q_rep)[0]
    region = None
    if kind == "internal" and len(points):
        images = np.array([S @ robot.frame_pose(p)[0] for p in points])
        center = 0.5 * (images.min(axis=0) + images.max(axis=0))  # bounding-box centre
        radius = float(np.max(np.linalg.norm(images - center, axis=1)))
        if radius <= spread * reach:
            region = TaskRegion(center=center, radius=radius)
    if values is not None:
        coords = {robot.joint_names.index(k): v for k, v in values.items()}
    else:
        coords = dict(enumerate(q_rep))
    gap = 0.0
    for j, v in coords.items():
        # A revolute joint's angle counts modulo 2π: the nearest turn of it to the range.
        turns = [v + 2 * np.pi * k for k in (-1, 0, 1)] if robot.revolute[j] else [v]
        gap = max(gap, min(max(robot.lower[j] - c, c - robot.upper[j], 0.0) for c in turns))
    return SingularSet(
        kind=kind,
        boundary=boundary,
        joints=tuple(joints),
        joint_names=tuple(robot.joint_names[j] for j in joints),
        values=values,
        q=q_rep,
        task_point=task_point,
        task_region=region,
        points=np.asarray(points),
        limit_gap=float(gap),
    )


# ----------------------------------------------------------------------------- region functions
class _Region:
    """Common part of the joint-space singular regions.

    Attributes:
        kind: ``"external"`` or ``"internal"`` (selects β or η and the fuzzy table).
        radius: Region radius b [rad] in joint space.
        scale: Factor of the region function: 1 for the normalised f = 1/ρ² − 1, 1/b² for the
            paper's f = 1/d² − 1/b² (eqs. (9)/(10)).
        singular_set: The set the region surrounds.
    """

    def __init__(self, singular_set: SingularSet, radius: float, normalized: bool) -> None:
        if not np.isfinite(radius) or radius <= 0:
            raise InvalidParameter("region radius b", radius, "a radius > 0 [rad]")
        self.singular_set = singular_set
        self.kind = singular_set.kind
        self.radius = float(radius)
        self.scale = 1.0 if normalized else 1.0 / radius**2

    def distance(self, q: np.ndarray) -> tuple[float, np.ndarray]:  # pragma: no cover - abstract
        """Normalised distance ρ(q) ≥ 0 (ρ < 1 inside) and its gradient ∂ρ/∂q, shape (n,)."""
        raise NotImplementedError

    def rho(self, q: np.ndarray) -> float:
        """Normalised distance ρ(q) alone (cheaper than :meth:`distance`)."""
        return self.distance(q)[0]

    def describe(self) -> str:
        """The set(s) the region surrounds, e.g. ``q2 = 0``."""
        return self.singular_set.describe()

    def region_function(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """Region function f(q) (≥ 0 inside the region) and its gradient, shape (n,)."""
        rho, grad = self.distance(q)
        rho = max(rho, 1e-12)
        f = self.scale * (1.0 / rho**2 - 1.0)
        return f, self.scale * (-2.0 / rho**3) * grad

    def inside(self, q: np.ndarray) -> bool:
        """Whether q lies inside the region (ρ < 1)."""
        return self.rho(q) < 1.0


class JointRegion(_Region):
    """Region around a set ``q_j = c``: ρ = d(q_j, c)/b with the wrapped angular distance d.

    With ``normalized=False`` the region function is exactly the paper's (9)/(10):
    f = 1/d² − 1/b². At d = 0 exactly the push direction is +q_j (a fixed, documented choice).
    """

    def __init__(self, singular_set: SingularSet, radius: float, *, revolute: bool,
                 normalized: bool = True) -> None:
        super().__init__(singular_set, radius, normalized)
        if singular_set.values is None or len(singular_set.joints) != 1:
            raise InvalidParameter("singular set", singular_set.describe(), "a set q_j = c")
        self.joint = singular_set.joints[0]
        self.value = float(next(iter(singular_set.values.values())))
        self.revolute = revolute
        self._n = len(singular_set.q)

    def __repr__(self) -> str:
        return (
            f"JointRegion({self.kind}, {self.singular_set.describe()}, b={self.radius:.4g} rad)"
        )

    def rho(self, q: np.ndarray) -> float:
        """ρ = |q_j − c|/b alone."""
        d = q[self.joint] - self.value
        if self.revolute:
            d = (d + math.pi) % (2 * math.pi) - math.pi
        return abs(float(d)) / self.radius

    def distance(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """ρ = |q_j − c|/b (wrapped for revolute joints) and ∂ρ/∂q."""
        d = q[self.joint] - self.value
        if self.revolute:
            d = (d + np.pi) % (2 * np.pi) - np.pi
        grad = np.zeros(self._n)
        grad[self.joint] = (1.0 if d >= 0 else -1.0) / self.radius
        return abs(d) / self.radius, grad


class ValueRegion(_Region):
    """Region around a set ``q_D = c_D`` of several joints: ρ = ‖q_D − c_D‖/b.

    The joint-space distance to such a set is exact (a planar 3R arm's stretched set
    {q2 = 0, q3 = 0}); angles are wrapped.
    """

    def __init__(self, singular_set: SingularSet, radius: float, *, revolute: np.ndarray,
                 normalized: bool = True) -> None:
        super().__init__(singular_set, radius, normalized)
        if singular_set.values is None:
            raise InvalidParameter("singular set", singular_set.describe(), "a set q_D = c_D")
        self.joints = np.array(singular_set.joints, dtype=np.intp)
        self.values = np.array(list(singular_set.values.values()), dtype=float)
        self.revolute = np.asarray(revolute, dtype=bool)[self.joints]
        self._n = len(singular_set.q)

    def __repr__(self) -> str:
        return f"ValueRegion({self.kind}, {self.singular_set.describe()}, b={self.radius:.4g} rad)"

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
        grad = np.zeros(self._n)
        if norm > 1e-15:
            grad[self.joints] = d / (norm * self.radius)
        else:
            grad[self.joints[0]] = 1.0 / self.radius
        return norm / self.radius, grad


class MeasureRegion(_Region):
    """Region around a coupled set: ρ = s_c(q)/s_b.

    s_c is the singularity measure with the factors of the robot's ``q_j = c`` sets divided out
    when the measure is |det J| (a product: |det J| vanishes on q_j = c for every other joint, so
    it carries a factor |2 sin((q_j − c)/2)|), so that this region does not also light up around
    those sets. s_b = s_c(q* + b n̂) with n̂ the unit gradient at the set: ρ = 1 at joint distance b.
    """

    def __init__(self, singular_set: SingularSet, radius: float, measure: SingularityMeasure,
                 joint_factors: tuple[tuple[int, float], ...] = (), *,
                 normalized: bool = True, others: tuple[SingularSet, ...] = ()) -> None:
        super().__init__(singular_set, radius, normalized)
        self.measure = measure
        self.factors = joint_factors if measure.kind == "abs_det" else ()
        # Every coupled set shares the one measure, so they share one region; it is as large as
        # the largest calibration among them.
        self.sets = (singular_set, *others)
        s_b = []
        for member in self.sets:
            q = member.q
            _, g = self._deflated(q)
            norm = float(np.linalg.norm(g))
            if norm < 1e-12:
                continue
            s_b.append(self._deflated(q + radius * g / norm)[0])
        if not s_b:
            raise InvalidParameter("singular set", singular_set.describe(), "a set where ∇s ≠ 0")
        self.s_b = max(max(s_b), 1e-12)

    def describe(self) -> str:
        """The coupled sets the region surrounds, joined by ``|``."""
        return " | ".join(m.describe() for m in self.sets)

    def __repr__(self) -> str:
        sets = "; ".join(m.describe() for m in self.sets)
        return f"MeasureRegion({self.kind}, {sets}, b={self.radius:.4g} rad, s_b={self.s_b:.4g})"

    def _deflated(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        # s_c is smooth across q_j = c but 0/0 on it: evaluate a hair beside the set there.
        shifted = None
        for j, c in self.factors:
            d = float(wrap_angle(q[j] - c))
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


def make_regions(
    robot: Robot,
    report: SingularityReport,
    *,
    b_external: float,
    b_internal: float,
    normalized: bool = True,
) -> list[_Region]:
    """One joint-space region per singular set of ``report``.

    Args:
        robot: The robot of the report.
        report: Output of :func:`find_singular_sets`.
        b_external: Radius b_E [rad] of regions around external sets.
        b_internal: Radius b_I [rad] of regions around internal sets.
        normalized: f = 1/ρ² − 1 (True) or the paper's unnormalised 1/d² − 1/b² (False).
    """
    meas = SingularityMeasure(robot, report.measure)
    factors = tuple(
        (s.joints[0], float(next(iter(s.values.values()))))
        for s in report.sets
        if s.values is not None and len(s.joints) == 1
    )
    regions: list[_Region] = []
    coupled = [s for s in report.sets if s.values is None]
    for s in report.sets:
        b = b_external if s.kind == "external" else b_internal
        if s.values is not None and len(s.joints) == 1:
            regions.append(
                JointRegion(s, b, revolute=bool(robot.revolute[s.joints[0]]), normalized=normalized)
            )
        elif s.values is not None:
            regions.append(ValueRegion(s, b, revolute=robot.revolute, normalized=normalized))
    if coupled:
        # One region for every coupled set: they share the measure, and separate regions on it
        # would all light up wherever it is small. Its kind is external if any set is.
        coupled.sort(key=lambda s: s.kind != "external")
        b = b_external if coupled[0].kind == "external" else b_internal
        regions.append(MeasureRegion(coupled[0], b, meas, factors, normalized=normalized,
                                     others=tuple(coupled[1:])))
    return regions
