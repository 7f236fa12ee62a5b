"""The regions drawn in the scene: a flat band or spherical shell, or a trace along a run.

Both are checked and normalised when they are made, so the drawing code and the legend can take
their values as they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from elregion.exceptions import InvalidParameter
from elregion.viz.meshcat.colors import color_int
from elregion.viz.meshcat.inputs import finite_float, vector3

__all__ = ["RegionShape", "RegionTrace", "check_regions"]


@dataclass(frozen=True)
class RegionShape:
    """A region drawn in the scene: a flat annulus band or a spherical shell.

    With a ``normal`` the region is the flat band ``r_inner <= |x - center| <= r_outer`` in the
    plane through ``center`` orthogonal to ``normal`` (for a planar robot: the outer workspace
    boundary band, or the band around the inner boundary). Without one it is the spherical shell
    between the two radii (for 3-D robots), drawn as two translucent spheres. Both boundary
    circles are drawn as lines as well (for a shell, in the three coordinate planes).

    The values are checked and normalised on construction: ``center`` and ``normal`` become tuples
    of floats (``normal`` of unit length) and ``color`` an int ``0xRRGGBB``.

    Attributes:
        center: Centre of the region in the world [m], shape (3,).
        normal: Normal of the band's plane, shape (3,) (any length > 0), or ``None`` for a shell.
        r_inner: Inner radius [m], ``0 <= r_inner < r_outer`` (0 gives a disc or a ball).
        r_outer: Outer radius [m].
        color: RGB colour, an int ``0xRRGGBB`` or three floats in [0, 1].
        opacity: Opacity of the band or shell in [0, 1] (the boundary lines are opaque).
        label: Name shown in the legend and used for the scene node.

    Raises:
        InvalidParameter: A value has the wrong shape, is not finite or out of range.
    """

    center: tuple[float, float, float]
    normal: tuple[float, float, float] | None
    r_inner: float
    r_outer: float
    color: int | tuple[float, float, float] = 0x9467BD
    opacity: float = 0.25
    label: str = "region"

    def __post_init__(self) -> None:
        center = vector3(self.center, "RegionShape.center")
        normal = None
        if self.normal is not None:
            n = np.array(vector3(self.normal, "RegionShape.normal"))
            length = float(np.linalg.norm(n))
            if length < 1e-12:
                raise InvalidParameter("RegionShape.normal", self.normal, "a non-zero 3-vector")
            normal = tuple(float(v) for v in n / length)
        r_inner = finite_float(self.r_inner, "RegionShape.r_inner")
        r_outer = finite_float(self.r_outer, "RegionShape.r_outer")
        if r_inner < 0 or r_outer <= r_inner:
            raise InvalidParameter(
                "RegionShape radii", (r_inner, r_outer), "0 <= r_inner < r_outer [m]"
            )
        opacity = finite_float(self.opacity, "RegionShape.opacity")
        if not 0.0 <= opacity <= 1.0:
            raise InvalidParameter("RegionShape.opacity", self.opacity, "a number in [0, 1]")
        if not isinstance(self.label, str) or not self.label.strip():
            raise InvalidParameter("RegionShape.label", self.label, "a non-empty string")
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "normal", normal)
        object.__setattr__(self, "r_inner", r_inner)
        object.__setattr__(self, "r_outer", r_outer)
        object.__setattr__(self, "color", color_int(self.color, "RegionShape.color"))
        object.__setattr__(self, "opacity", opacity)


@dataclass(frozen=True, eq=False)
class RegionTrace:
    """A region drawn where a run met it, for robots whose regions are not flat bands.

    A translucent tube of radius ``radius`` follows each stretch of tool positions the run spent
    inside the region (a stretch of one point is a ball), and an opaque ball of twice that radius
    marks each of ``marks`` (for example where the run came closest to the singular set). Nothing
    is drawn around the rest of the workspace, so the trace does not hide the robot.

    The values are checked and normalised on construction: ``paths`` becomes a tuple of
    read-only float arrays, ``marks`` one array (possibly empty), ``color`` an int ``0xRRGGBB``.

    Attributes:
        paths: Stretches of tool positions inside the region [m], each of shape (m, 3), m >= 1.
        marks: Points to mark [m], shape (k, 3), k >= 0.
        radius: Tube radius [m], > 0.
        color: RGB colour, an int ``0xRRGGBB`` or three floats in [0, 1].
        opacity: Opacity of the tube in [0, 1] (the marks are opaque).
        label: Name shown in the legend and used for the scene node.

    Raises:
        InvalidParameter: A value has the wrong shape, is not finite or out of range, or there is
            nothing to draw (no path and no mark).
    """

    paths: tuple[np.ndarray, ...]
    marks: np.ndarray
    radius: float
    color: int | tuple[float, float, float] = 0xFF7F0E
    opacity: float = 0.35
    label: str = "region"

    def __post_init__(self) -> None:
        try:
            paths = tuple(np.array(p, dtype=float) for p in self.paths)
            marks = np.array(self.marks, dtype=float).reshape(-1, 3)
        except (TypeError, ValueError) as e:
            raise InvalidParameter(
                "RegionTrace paths/marks", (self.paths, self.marks), "positions [m] of shape (m, 3)"
            ) from e
        for p in (*paths, marks):
            if p.ndim != 2 or p.shape[1] != 3 or not np.all(np.isfinite(p)):
                raise InvalidParameter(
                    "RegionTrace paths/marks", p.shape, "finite positions [m] of shape (m, 3)"
                )
        paths = tuple(p for p in paths if len(p))
        if not paths and not len(marks):
            raise InvalidParameter("RegionTrace", "no path and no mark", "something to draw")
        radius = finite_float(self.radius, "RegionTrace.radius")
        if radius <= 0:
            raise InvalidParameter("RegionTrace.radius", self.radius, "a radius > 0 [m]")
        opacity = finite_float(self.opacity, "RegionTrace.opacity")
        if not 0.0 <= opacity <= 1.0:
            raise InvalidParameter("RegionTrace.opacity", self.opacity, "a number in [0, 1]")
        if not isinstance(self.label, str) or not self.label.strip():
            raise InvalidParameter("RegionTrace.label", self.label, "a non-empty string")
        for p in (*paths, marks):
            p.setflags(write=False)
        object.__setattr__(self, "paths", paths)
        object.__setattr__(self, "marks", marks)
        object.__setattr__(self, "radius", radius)
        object.__setattr__(self, "color", color_int(self.color, "RegionTrace.color"))
        object.__setattr__(self, "opacity", opacity)


def check_regions(regions: object) -> list[RegionShape | RegionTrace]:
    """The regions to draw as a list; one region alone is taken as a list of one.

    Raises:
        InvalidParameter: ``regions`` is not a sequence of :class:`RegionShape` and
            :class:`RegionTrace`.
    """
    if isinstance(regions, (RegionShape, RegionTrace)):
        return [regions]
    try:
        shapes = list(regions)  # type: ignore[call-overload]
    except TypeError as e:
        raise InvalidParameter("regions", regions, "a sequence of RegionShape/RegionTrace") from e
    bad = [r for r in shapes if not isinstance(r, (RegionShape, RegionTrace))]
    if bad:
        raise InvalidParameter("regions", bad[0], "a sequence of RegionShape/RegionTrace")
    return shapes
