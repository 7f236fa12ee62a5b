"""Internal task-space regions (18)–(19) around the image of an internal set."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from elregion.exceptions import InvalidParameter
from elregion.regions.potentials import check_order

if TYPE_CHECKING:
    from elregion.singular.measure import SingularityReport

__all__ = ["TaskSpaceRegion", "task_regions_of"]


@dataclass(frozen=True)
class TaskSpaceRegion:
    """An internal task-space singular region (18)–(19) around x_r.

    Attributes:
        center: Reference point x_r [m] along the task's translation axes, shape (mp,).
        a: Radius of the region [m] (tracking is off inside it).
        a_r: Radius of the transition region [m], a_r > a.
        Ni: Even order of the region functions.
        label: What it surrounds, for legends.
        boundary: The set's: ``"inner"`` (it bounds the workspace from inside), ``"none"``, or
            None (not known: the region is never dropped for a set passed through).
    """

    center: np.ndarray
    a: float
    a_r: float
    Ni: int = 2
    label: str = "internal task region"
    boundary: str | None = None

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

    def spec(self) -> dict:
        """The region as the compiled core receives it (plain values)."""
        return {"center": np.asarray(self.center, dtype=float), "a": float(self.a),
                "a_r": float(self.a_r), "c": float(self.c), "Ni": int(self.Ni)}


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
                                          Ni=Ni, label=s.describe(), boundary=s.boundary))
    return shapes
