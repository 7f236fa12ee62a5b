"""The reference checked before a run: can the arm follow it at all?

A controller tracks the reference it is given; where that reference asks for the impossible, no
controller does well, and the run's metrics do not say why. :func:`check_reference` looks at the
reference alone, on the run's sample times, before anything runs:

* **unreachable** — how long the joint reference's task image misses the task path asked for
  by more than a tolerance (the IK's residual: a point out of reach, a joint held at its limit,
  a damped passage through a singular set); a joint-space trajectory is its own image, never
  unreachable;
* **inside a singular region** — how long q_d is inside each region {ρ < 1} (naming its set):
  there the controller pushes the arm out while the reference sits inside;
* **starts inside** — whether q_d(0) is inside a region;
* **beyond a joint limit** — how long q_d is outside a joint's limits, and by how much.

Each finding is one line (:attr:`ReferenceCheck.findings`): ``elregion simulate`` and ``compare``
print them as warnings on stderr and put the figures under ``reference_check`` in ``--json``;
``--strict`` refuses to run with any. In Python, call it (or :func:`check_setup` on a setup)
before :func:`elregion.simulate` or a hardware loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from elregion.trajectories import Trajectory, check_trajectory

if TYPE_CHECKING:
    from elregion.regions import Region
    from elregion.robot import Robot
    from elregion.simulation.build import Setup
    from elregion.singular.measure import SingularityReport

__all__ = ["DEFAULT_TOLERANCE", "ReferenceCheck", "RegionFinding", "check_reference",
           "check_setup"]

DEFAULT_TOLERANCE = 1e-3
"""[m] A reference whose task image misses the path by more than this is unreachable there."""


@dataclass(frozen=True)
class RegionFinding:
    """The reference inside one singular region.

    Attributes:
        name: What the region surrounds (its set, ``q2 = 0``).
        kind: ``external`` or ``internal``.
        inside_s: Time q_d is inside it [s].
        first_s: When q_d first enters it [s] (None: never).
        min_rho: The smallest ρ(q_d) (< 1 inside).
    """

    name: str
    kind: str
    inside_s: float
    first_s: float | None
    min_rho: float


@dataclass(frozen=True)
class ReferenceCheck:
    """What :func:`check_reference` found (times over the checked samples).

    Attributes:
        duration_s: The time checked [s].
        tolerance_m: The reachability tolerance [m].
        unreachable_s: Time the task image misses the path by more than the tolerance [s].
        first_unreachable_s: When it first does [s] (None: never).
        max_residual_m: Its largest miss [m] (None: a joint-space trajectory).
        regions: One :class:`RegionFinding` per region q_d enters.
        starts_inside: The set whose region q_d(0) is in (None: none).
        beyond_limits: Per joint whose q_d leaves its limits: name, time [s], largest excess.
    """

    duration_s: float
    tolerance_m: float
    unreachable_s: float = 0.0
    first_unreachable_s: float | None = None
    max_residual_m: float | None = None
    regions: tuple[RegionFinding, ...] = ()
    starts_inside: str | None = None
    beyond_limits: tuple[dict, ...] = field(default_factory=tuple)

    @property
    def findings(self) -> list[str]:
        """One line per finding (empty: the reference looks followable)."""
        out = []
        if self.unreachable_s > 0 and self.max_residual_m is not None \
                and self.first_unreachable_s is not None:  # a task path (its residuals)
            out.append(f"the reference is unreachable for {_s(self.unreachable_s)} of "
                       f"{_s(self.duration_s)}: its task image misses the path by up to "
                       f"{self.max_residual_m * 1e3:.3g} mm (tolerance "
                       f"{self.tolerance_m * 1e3:.3g} mm), first at t = "
                       f"{self.first_unreachable_s:.4g} s")
        if self.starts_inside is not None:
            kind = next((f"{r.kind} " for r in self.regions if r.name == self.starts_inside), "")
            out.append(f"the reference starts inside the {kind}singular region of "
                       f"{self.starts_inside}")
        for r in self.regions:
            out.append(f"the reference is inside the {r.kind} singular region of {r.name} for "
                       f"{_s(r.inside_s)} (first at t = {r.first_s:.4g} s, smallest "
                       f"rho {r.min_rho:.3g})")
        for b in self.beyond_limits:
            out.append(f"the reference is beyond the limits of joint {b['joint']} for "
                       f"{_s(b['beyond_s'])} (by up to {b['max_excess']:.3g})")
        return out

    @property
    def ok(self) -> bool:
        """Whether nothing was found."""
        return not self.findings

    def to_json(self) -> dict:
        """The figures as plain data (``reference_check`` of ``--json``)."""
        return {
            "duration_s": self.duration_s, "tolerance_m": self.tolerance_m,
            "unreachable_s": self.unreachable_s,
            "first_unreachable_s": self.first_unreachable_s,
            "max_residual_m": self.max_residual_m,
            "regions": [{"name": r.name, "kind": r.kind, "inside_s": r.inside_s,
                         "first_s": r.first_s, "min_rho": r.min_rho} for r in self.regions],
            "starts_inside": self.starts_inside,
            "beyond_limits": [dict(b) for b in self.beyond_limits],
            "findings": self.findings,
        }


def _s(seconds: float) -> str:
    return f"{seconds:.3g} s"


_CHUNK = 65_536  # sample times checked at once


class _Tally:
    """Per mask (a region, a joint's limits, the reach): how many samples hold it, and when.

    With the extremes the findings report (smallest ρ, largest excess and residual).
    """

    def __init__(self, regions: int, joints: int) -> None:
        self.counts: dict = {}
        self.first: dict = {}
        self.min_rho = [math.inf] * regions
        self.max_excess = [-math.inf] * joints
        self.max_residual: float | None = None
        self.starts: str | None = None

    def add(self, key: object, mask: np.ndarray, t: np.ndarray) -> None:
        if not np.any(mask):
            return
        self.counts[key] = self.counts.get(key, 0) + int(np.count_nonzero(mask))
        if key not in self.first:
            self.first[key] = float(t[int(np.argmax(mask))])

    def time(self, key: object, dt: float) -> tuple[float, float | None]:
        """Time the mask holds [s] (each sample stands for dt), and its first time."""
        if key not in self.counts:
            return 0.0, None
        return float(self.counts[key] * dt), self.first[key]


def check_reference(robot: Robot, trajectory: Trajectory, report: SingularityReport | None = None,
                    *, regions: list[Region] | None = None, duration: float | None = None,
                    dt: float = 0.001, tolerance: float = DEFAULT_TOLERANCE,
                    b_external: float = math.pi / 12,
                    b_internal: float = math.pi / 12) -> ReferenceCheck:
    """Check a reference before a run (see the module docstring).

    Args:
        robot: The robot.
        trajectory: The reference (an :class:`elregion.Trajectory`, a solved task path too).
        report: Its singular sets (``elregion.find_singular_sets``), whose regions of radius
            ``b_external``/``b_internal`` [rad] are checked; or
        regions: those regions themselves (a setup's).
        duration: The time to check [s] (None: the trajectory's duration, else its period, else
            20 s).
        dt: The sample spacing [s] (a run's control period).
        tolerance: Reachability tolerance on the task error [m].
        b_external: Radius b_E of the regions of external sets, made from ``report`` [rad].
        b_internal: Radius b_I of the regions of internal sets [rad].
    """
    from elregion.exceptions import InvalidParameter

    trajectory = check_trajectory(trajectory, robot)
    if regions is None:
        from elregion.regions import make_regions

        regions = [] if report is None else make_regions(robot, report, b_external=b_external,
                                                         b_internal=b_internal)
    if duration is None:
        duration = trajectory.duration or trajectory.period or 20.0
    if not (math.isfinite(duration) and duration >= 0 and math.isfinite(dt) and dt > 0):
        raise InvalidParameter("duration, dt", (duration, dt), "a time >= 0 and a step > 0 [s]")
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise InvalidParameter("tolerance", tolerance, "a task error > 0 [m]")
    rows = int(round(duration / dt)) + 1
    tally = _Tally(len(regions), robot.n)
    for lo in range(0, rows, _CHUNK):  # a chunk of the sample times at a time: bounded memory
        t = np.arange(lo, min(lo + _CHUNK, rows)) * dt
        q_d = np.atleast_2d(np.asarray(trajectory.joint(t)[0], dtype=float))
        residual = trajectory.residual(t)
        if residual is not None:
            residual = np.asarray(residual, dtype=float)
            if residual.size:  # numpy's max: NaN if any is
                chunk = float(np.max(residual))
                tally.max_residual = chunk if tally.max_residual is None else \
                    float(np.max([tally.max_residual, chunk]))
            elif tally.max_residual is None:
                tally.max_residual = 0.0
            tally.add("unreachable", ~(residual <= tolerance), t)
        for i, region in enumerate(regions):
            rho = np.asarray(region.rho_of_states(q_d), dtype=float)
            inside = rho < 1.0
            tally.add(i, inside, t)
            if np.any(inside):
                tally.min_rho[i] = min(tally.min_rho[i], float(np.nanmin(rho)))
            if lo == 0 and inside[0] and tally.starts is None:
                tally.starts = region.describe()
        for j in range(robot.n):
            excess = np.maximum(robot.lower[j] - q_d[:, j], q_d[:, j] - robot.upper[j])
            tally.add(("joint", j), excess > 1e-9, t)
            if np.any(excess > 1e-9):
                tally.max_excess[j] = max(tally.max_excess[j], float(np.max(excess)))
    unreachable, first_unreachable = tally.time("unreachable", dt)
    max_residual = tally.max_residual
    found = []
    for i, region in enumerate(regions):
        seconds, first = tally.time(i, dt)
        if first is not None:
            found.append(RegionFinding(region.describe(), region.kind, seconds, first,
                                       tally.min_rho[i]))
    beyond = []
    for j, name in enumerate(robot.joint_names):
        seconds, first = tally.time(("joint", j), dt)
        if first is not None:
            beyond.append({"joint": name, "beyond_s": seconds,
                           "max_excess": tally.max_excess[j]})
    starts = tally.starts
    return ReferenceCheck(duration_s=float(duration), tolerance_m=float(tolerance),
                          unreachable_s=unreachable, first_unreachable_s=first_unreachable,
                          max_residual_m=max_residual, regions=tuple(found), starts_inside=starts,
                          beyond_limits=tuple(beyond))


def check_setup(setup: Setup, *, tolerance: float = DEFAULT_TOLERANCE) -> ReferenceCheck:
    """:func:`check_reference` of a setup: its robot, trajectory, regions and run times."""
    sc = setup.scenario
    trajectory = setup.controller.trajectory or setup.trajectory
    return check_reference(setup.robot, trajectory, regions=setup.regions, duration=sc.duration,
                           dt=sc.dt, tolerance=tolerance)

