r"""Singular regions: the one region interface of elregion.

A :class:`Region` is a neighbourhood of a joint-space set (a singular set, later also a joint
limit) described by a normalised distance ρ(q): ρ < 1 inside, ρ = 1 on the boundary, at joint
distance b (``radius`` [rad]) from the set. Its region function is f = s (1/ρ² − 1) ≥ 0 inside
(s = 1 normalised, or 1/b² for the paper's (9)/(10)), and its push (27) is the gradient of the
potential α_s (c/N) max(f, 0)^N, capped in magnitude
(:func:`elregion.regions.potentials.region_push`).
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

Modules: :mod:`~elregion.regions.base` (the interface), :mod:`~elregion.regions.singular`
(regions of singular sets), :mod:`~elregion.regions.limits` (joint limits),
:mod:`~elregion.regions.task` (task-space regions).
"""

from elregion.regions.base import PASSES, REGION_KINDS, Region, RegionGeometry, RegionPush
from elregion.regions.limits import JointLimitRegion, joint_limit_regions, limit_bands
from elregion.regions.singular import JointRegion, MeasureRegion, ValueRegion, make_regions
from elregion.regions.task import TaskSpaceRegion, task_regions_of

__all__ = [
    "PASSES",
    "REGION_KINDS",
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
