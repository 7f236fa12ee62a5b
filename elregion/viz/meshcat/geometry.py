"""Pure geometry of the scene, in world coordinates [m]: no meshcat, no robot.

Transforms, circles and bands, thinned and dashed polylines, tubes and balls as triangle meshes,
the camera framing and the floor grid. Meshes are returned as vertices (v, 3) [m] and triangles
(f, 3) of vertex indices, counter-clockwise seen from outside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "FOV_DEG",
    "Framing",
    "annulus",
    "ball",
    "circle",
    "dashes",
    "floor_grid",
    "frame_camera",
    "merged",
    "plane_basis",
    "resample",
    "rotation_x",
    "thin",
    "translation",
    "tube",
]

#: Vertical field of view of the camera [deg].
FOV_DEG = 40.0
_ASPECT = 4.0 / 3.0  # window aspect ratio assumed when framing (wider windows show more)
_FILL = 0.9  # fraction of the view the drawing's bounding box should fill

Mesh = tuple[np.ndarray, np.ndarray]


# ----------------------------------------------------------------------------- transforms
def translation(v: np.ndarray) -> np.ndarray:
    """The homogeneous transform (4, 4) of a translation by ``v`` [m], shape (3,)."""
    T = np.eye(4)
    T[:3, 3] = v
    return T


def rotation_x(angle: float) -> np.ndarray:
    """The homogeneous transform (4, 4) of a rotation by ``angle`` [rad] about x."""
    c, s = math.cos(angle), math.sin(angle)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,) that span the plane orthogonal to ``normal`` (3,), right-handed."""
    helper = np.eye(3)[int(np.argmin(np.abs(normal)))]  # the axis least along the normal
    e1 = np.cross(normal, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(normal, e1)


# ----------------------------------------------------------------------------- circles and bands
def circle(center: np.ndarray, normal: np.ndarray, radius: float, n: int = 160) -> np.ndarray:
    """Points (n, 3) [m] on a circle around ``normal``, without repeating the first."""
    e1, e2 = plane_basis(normal)
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return center + radius * (np.cos(a)[:, None] * e1 + np.sin(a)[:, None] * e2)


def annulus(
    center: np.ndarray, normal: np.ndarray, r_inner: float, r_outer: float, n: int = 160
) -> Mesh:
    """Vertices (v, 3) [m] and triangles (f, 3) of a flat band (a disc when r_inner = 0)."""
    outer = circle(center, normal, r_outer, n)
    i = np.arange(n)
    j = (i + 1) % n
    if r_inner <= 0:
        vertices = np.vstack([center, outer])
        faces = np.column_stack([np.zeros(n, dtype=int), 1 + i, 1 + j])
    else:
        vertices = np.vstack([circle(center, normal, r_inner, n), outer])
        faces = np.vstack([np.column_stack([i, n + i, j]), np.column_stack([j, n + i, n + j])])
    return vertices, faces


# ----------------------------------------------------------------------------- polylines
def thin(points: np.ndarray, max_points: int) -> np.ndarray:
    """Every s-th point (p, 3) so that at most ``max_points`` remain, the last one included."""
    if len(points) <= max_points:
        return points
    step = math.ceil((len(points) - 1) / (max_points - 1))
    idx = np.arange(0, len(points), step)
    if idx[-1] != len(points) - 1:
        idx = np.append(idx, len(points) - 1)
    return points[idx]


def _arc_length(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segment lengths (p - 1,) and arc length at each point (p,) [m] of a polyline."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return seg, np.concatenate([[0.0], np.cumsum(seg)])


def _at_arc(points: np.ndarray, seg: np.ndarray, arc: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points (len(s), 3) [m] at arc lengths ``s`` along a polyline."""
    keep = np.concatenate([[True], seg > 0])  # np.interp needs increasing abscissae
    return np.column_stack([np.interp(s, arc[keep], points[keep, k]) for k in range(3)])


def dashes(points: np.ndarray, period: float, max_points: int) -> np.ndarray:
    """Segment ends (2 d, 3) [m] of a dashed line along a polyline (dash = gap = period / 2).

    The period [m] is lengthened when the line would otherwise need more than ``max_points``
    ends.
    """
    seg, arc = _arc_length(points)
    length = float(arc[-1])
    period = max(period, 2 * length / max_points)
    s = np.arange(0.0, length, period / 2)
    if len(s) % 2:
        s = np.append(s, length)
    return _at_arc(points, seg, arc, s)


def resample(points: np.ndarray, spacing: float, max_points: int) -> np.ndarray:
    """Points (p, 3) [m] along a polyline about ``spacing`` [m] apart (fewer if it is long).

    A polyline shorter than half the spacing becomes its first point alone.
    """
    seg, arc = _arc_length(points)
    length = float(arc[-1])
    if length < 0.5 * spacing:
        return points[:1]
    n = min(max_points, math.ceil(length / spacing)) + 1
    return _at_arc(points, seg, arc, np.linspace(0.0, length, n))


# ----------------------------------------------------------------------------- tubes and balls
def _ring_strip(rings: int, n: int) -> np.ndarray:
    """Triangles (f, 3) joining consecutive rings of ``n`` vertices each, stored ring by ring."""
    i = np.arange(rings - 1)[:, None] * n
    k = np.arange(n)[None, :]
    a0, a1 = (i + k).ravel(), (i + (k + 1) % n).ravel()
    b0, b1 = a0 + n, a1 + n
    return np.vstack([np.column_stack([a0, b0, a1]), np.column_stack([a1, b0, b1])])


def tube(points: np.ndarray, radius: float, sides: int = 12) -> Mesh:
    """Vertices (v, 3) [m] and triangles (f, 3) of an open tube around a polyline (p >= 2)."""
    tangents = np.gradient(points, axis=0)
    tangents /= np.maximum(np.linalg.norm(tangents, axis=1, keepdims=True), 1e-12)
    normal = plane_basis(tangents[0])[0]
    rings = []
    a = np.linspace(0.0, 2 * math.pi, sides, endpoint=False)
    for p, t in zip(points, tangents):
        # Parallel transport: the ring turns with the path, not about it.
        normal = normal - (normal @ t) * t
        length = float(np.linalg.norm(normal))
        normal = normal / length if length > 1e-9 else plane_basis(t)[0]
        binormal = np.cross(t, normal)
        rings.append(p + radius * (np.cos(a)[:, None] * normal + np.sin(a)[:, None] * binormal))
    return np.vstack(rings), _ring_strip(len(points), sides)


def ball(center: np.ndarray, radius: float, n: int = 10) -> Mesh:
    """Vertices (v, 3) [m] and triangles (f, 3) of a sphere (n meridians, n / 2 + 1 rings).

    Each pole is a ring of ``n`` coincident vertices, so the triangles touching it are
    degenerate in space though not in their indices.
    """
    lat = np.linspace(0.0, math.pi, n // 2 + 1)
    lon = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    ring = np.stack([np.outer(np.sin(lat), np.cos(lon)), np.outer(np.sin(lat), np.sin(lon)),
                     np.outer(np.cos(lat), np.ones(n))], axis=-1).reshape(-1, 3)
    return center + radius * ring, _ring_strip(len(lat), n)


def merged(meshes: list[Mesh]) -> Mesh:
    """One mesh (vertices (v, 3), triangles (f, 3)) from several."""
    offsets = np.cumsum([0] + [len(v) for v, _ in meshes])
    return (np.vstack([v for v, _ in meshes]),
            np.vstack([f + o for (_, f), o in zip(meshes, offsets)]))


# ----------------------------------------------------------------------------- camera and floor
@dataclass(frozen=True)
class Framing:
    """Where the drawing is and where the camera looks from (world coordinates [m]).

    Attributes:
        lo: Lower corner of the drawing's bounding box, shape (3,).
        hi: Upper corner, shape (3,).
        center: Centre of the box, shape (3,); the scene puts it at the viewer's origin.
        camera: Camera position relative to the centre, shape (3,).
    """

    lo: np.ndarray
    hi: np.ndarray
    center: np.ndarray
    camera: np.ndarray


def _camera_basis(view: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Right and up unit vectors (3,) of a camera looking along ``view`` with z up."""
    up = np.array([0.0, 0.0, 1.0])
    right = np.cross(view, up)
    right /= np.linalg.norm(right)
    return right, np.cross(right, view)


def frame_camera(spheres: list[tuple[np.ndarray, float]], view: np.ndarray) -> Framing:
    """Bounding box of the drawing and a camera position that makes it fill the view.

    Args:
        spheres: Spheres (centre [m] (3,), radius [m]) that enclose everything drawn.
        view: Unit direction from the camera to the drawing, shape (3,), not vertical.

    Returns:
        The framing: the camera at the distance where every sphere fits in a window of
        :data:`FOV_DEG` by 4:3, the box filling about 90 % of it.
    """
    centers = np.array([c for c, _ in spheres])
    radii = np.array([r for _, r in spheres])
    lo = np.min(centers - radii[:, None], axis=0)
    hi = np.max(centers + radii[:, None], axis=0)
    center = 0.5 * (lo + hi)
    right, up = _camera_basis(view)
    rel = centers - center
    tan_v = math.tan(math.radians(FOV_DEG) / 2) * _FILL
    # A sphere at depth d + s (s = rel . view) fits when |rel . up| + r <= (d + s) tan_v, and the
    # same across with the aspect ratio.
    need_v = (np.abs(rel @ up) + radii) / tan_v - rel @ view
    need_h = (np.abs(rel @ right) + radii) / (tan_v * _ASPECT) - rel @ view
    dist = max(float(np.max(need_v)), float(np.max(need_h)), 0.05)
    return Framing(lo, hi, center, -dist * view)


def _nice_step(span: float) -> float:
    """A round grid spacing [m] (1, 2, 2.5 or 5 times a power of ten) near ``span``."""
    power = 10.0 ** math.floor(math.log10(span))
    return power * min((1.0, 2.0, 2.5, 5.0, 10.0), key=lambda m: abs(m * power - span))


def floor_grid(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Segment ends (2 m, 3) [m] of a square floor grid under a bounding box ``lo``..``hi``.

    It replaces the viewer's 20 m grid, which is far larger than an arm and reaches behind the
    camera (headless Chromium's software renderer then draws only the lines wholly in front).
    """
    extent = 1.3 * max(float(hi[0] - lo[0]), float(hi[1] - lo[1]), 1e-3)
    step = _nice_step(extent / 8)
    half = math.ceil(extent / 2 / step) * step
    cx, cy = (round(float(v) / step) * step for v in 0.5 * (lo[:2] + hi[:2]))
    z = min(0.0, float(lo[2]))
    ticks = np.arange(-half, half + 0.5 * step, step)
    ends = []
    for k in ticks:
        ends += [[cx + k, cy - half, z], [cx + k, cy + half, z]]
        ends += [[cx - half, cy + k, z], [cx + half, cy + k, z]]
    return np.array(ends)
