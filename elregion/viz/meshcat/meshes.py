"""Mesh visuals as a few simplified triangle meshes, one per colour, read through trimesh.

Mesh files are not embedded as they are: a UR5's Collada files are 6.7 MB, a Panda's 10.6 MB,
a third more in base64. :func:`mesh_parts` turns a visual into :class:`MeshPart` s instead:

- Colours. A Collada file without a URDF material keeps its materials' colours: trimesh reads it
  (with pycollada), and its triangles are grouped by material colour. The result is used only if
  its bounding box is the one of the mesh Pinocchio loaded, to 1e-3 of its size: a file whose up
  axis or unit the two readers apply differently is drawn in one colour rather than misplaced.
  A textured material is drawn in the mean colour of its texture where the mesh samples it.
  Every other mesh is drawn in its URDF colour, from the triangles Pinocchio loaded (URDF scale
  applied).
- Simplification (:func:`simplify`). The vertices in each cube of a grid of side ``cell`` are
  merged into one (trimesh's vertex merging on coordinates measured in cells), and the triangles
  that collapse or repeat are dropped. With a cell of about a pixel at the framed view, detail
  below a pixel is lost and the shape is kept to about a pixel. Quadric decimation
  (fast-simplification) was measured as the alternative and not taken: on UR5's non-manifold
  housings it missed its triangle budget by half and still moved the surface by 2-3 cells, at
  0.4 s per part.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from elregion.viz.meshcat.colors import color_int
from elregion.viz.meshcat.geometry import merged

__all__ = ["MeshPart", "mesh_parts", "read_colored_parts", "simplify"]

_HINT = "the HTML export reads meshes with trimesh and pycollada: pip install 'elregion[viz]'"
_NO_MATERIAL = (0xB3B3B3, 1.0)  # colour and opacity of Collada triangles without a material


@dataclass(frozen=True)
class MeshPart:
    """Triangles of one colour of a mesh visual, in the geometry's frame (URDF scale applied).

    Attributes:
        vertices: Vertex positions [m], shape (v, 3).
        faces: Triangles as vertex indices, shape (f, 3).
        color: RGB colour, ``0xRRGGBB``.
        opacity: Opacity in [0, 1].
    """

    vertices: np.ndarray
    faces: np.ndarray
    color: int
    opacity: float


def _import_trimesh(collada: bool = False) -> Any:
    """trimesh, and for Collada files pycollada too (trimesh reads .dae only with it)."""
    try:
        import trimesh
    except ImportError as e:
        raise ImportError(_HINT) from e
    if collada and importlib.util.find_spec("collada") is None:
        raise ImportError(_HINT)
    return trimesh


def simplify(vertices: np.ndarray, faces: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """A mesh simplified by vertex clustering: vertices (v, 3) [m] and triangles (f, 3).

    The vertices in each cube of side ``cell`` [m] of a grid are merged into one of them (so
    every vertex stays on the original surface); triangles that collapse (two corners in one
    cube) or repeat with the same orientation are dropped (the reverse of a triangle is its
    back face: kept), and so are unused vertices. ``cell <= 0`` only drops those triangles and
    vertices.

    Args:
        vertices: Vertex positions [m], shape (v, 3).
        faces: Triangles as vertex indices, shape (f, 3).
        cell: Side of the grid's cubes [m].

    Returns:
        The simplified vertices [m] (v', 3) and triangles (f', 3), f' <= f.
    """
    trimesh = _import_trimesh()
    vertices = np.asarray(vertices, dtype=float)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if cell > 0 and len(vertices):
        # merge_vertices rounds coordinates to digits_vertex decimals before comparing them: on
        # coordinates measured in cells, 0 decimals puts the vertices of each cube together.
        mesh = trimesh.Trimesh(vertices / cell, faces, process=False)
        mesh.merge_vertices(digits_vertex=0)
        vertices = np.asarray(mesh.vertices, dtype=float) * cell
        faces = np.asarray(mesh.faces, dtype=np.int64)
    # By index, not by area: a triangle with two coincident corners that are distinct vertices
    # (the pole of a UV sphere) is kept, as it was loaded.
    a, b, c = faces.T
    faces = faces[(a != b) & (b != c) & (a != c)]
    # The same triangle with the same orientation once: rotate each to start at its smallest
    # index, so that equal rotations compare equal and a reversed triangle does not.
    first = np.argmin(faces, axis=1)[:, None]
    faces = np.unique(np.take_along_axis(faces, (first + np.arange(3)) % 3, axis=1), axis=0)
    used, index = np.unique(faces, return_inverse=True)
    return vertices[used], index.reshape(-1, 3)


def _material_color(trimesh: Any, mesh: Any) -> tuple[int, float]:
    """Colour ``0xRRGGBB`` and opacity of a mesh's material as trimesh read it."""
    visual = mesh.visual
    material = getattr(visual, "material", None)
    if material is None:
        return _NO_MATERIAL
    rgba = np.asarray(material.main_color, dtype=float).ravel()[:4] / 255.0
    image = getattr(material, "baseColorTexture", None)
    if image is None:
        image = getattr(material, "image", None)
    uv = getattr(visual, "uv", None)
    if image is not None and uv is not None and len(uv):
        # The viewer gets no texture: the mean of the texels the mesh uses stands for it.
        texels = trimesh.visual.color.uv_to_color(np.asarray(uv), image)
        rgba = rgba * np.asarray(texels, dtype=float).mean(axis=0)[:4] / 255.0
    rgba = np.clip(rgba, 0.0, 1.0)
    return color_int(rgba[:3], "material colour"), float(rgba[3]) if rgba.size > 3 else 1.0


def read_colored_parts(path: str | Path) -> list[MeshPart] | None:
    """The triangles of a mesh file grouped by material colour, in the file's frame [m].

    The file's scene graph (node transforms) and its unit are applied; the URDF scale is not.

    Args:
        path: A mesh file trimesh reads (Collada, OBJ, STL, glTF, ...).

    Returns:
        One part per colour, unsimplified, or None when the file cannot be read or holds no
        triangle.

    Raises:
        ImportError: trimesh (or, for a Collada file, pycollada) is not installed.
    """
    path = Path(path)
    trimesh = _import_trimesh(collada=path.suffix.lower() == ".dae")
    try:
        scene = trimesh.load(path, force="scene", process=False)
        if scene.units not in (None, "meters", "m"):
            scene = scene.convert_units("meters")
        meshes = [m for m in scene.dump(concatenate=False) if len(getattr(m, "faces", ()))]
    except ImportError:
        raise
    except Exception:
        # The readers behind trimesh raise anything on a broken file (XML, pycollada, numpy
        # errors); the caller then draws the triangles Pinocchio loaded instead.
        return None
    groups: dict[tuple[int, float], list[tuple[np.ndarray, np.ndarray]]] = {}
    for mesh in meshes:
        key = _material_color(trimesh, mesh)
        groups.setdefault(key, []).append(
            (np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int64))
        )
    parts = [MeshPart(*merged(pieces), color, opacity)
             for (color, opacity), pieces in groups.items()]
    return parts or None


def _bvh(geom: pin.GeometryObject) -> Any:
    """The mesh Pinocchio loaded for a visual (a coal ``BVHModel``), or None."""
    shape = geom.geometry
    if not type(shape).__name__.startswith("BVHModel") or shape.num_tris == 0:
        return None
    return shape


def _bvh_triangles(shape: Any) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (v, 3) [m] (URDF scale applied) and triangles (f, 3) of a ``BVHModel``."""
    tris = [shape.tri_indices(i) for i in range(shape.num_tris)]
    faces = np.array([[tri[0], tri[1], tri[2]] for tri in tris], dtype=np.int64)
    return np.asarray(shape.vertices(), dtype=float), faces


def _same_box(parts: list[MeshPart], vertices: np.ndarray) -> bool:
    """Whether the parts span the bounding box of ``vertices`` (v, 3), to 1e-3 of its size."""
    lo = np.min([p.vertices.min(axis=0) for p in parts], axis=0)
    hi = np.max([p.vertices.max(axis=0) for p in parts], axis=0)
    size = float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0)))
    tol = 1e-3 * size + 1e-9
    return bool(np.allclose(lo, vertices.min(axis=0), atol=tol)
                and np.allclose(hi, vertices.max(axis=0), atol=tol))


def mesh_parts(geom: pin.GeometryObject, cell: float) -> list[MeshPart] | None:
    """A visual's mesh as simplified triangles per colour, in the geometry's frame [m].

    Args:
        geom: A visual of the robot's visual model.
        cell: Side [m] of the cubes of :func:`simplify`.

    Returns:
        The parts (see the module docstring for their colours), or None when the visual is no
        mesh or has no triangle.

    Raises:
        ImportError: trimesh (or pycollada for a Collada file) is not installed.
    """
    path = Path(geom.meshPath) if geom.meshPath and Path(geom.meshPath).is_file() else None
    scale = np.asarray(geom.meshScale, dtype=float)
    rgba = np.clip(np.asarray(geom.meshColor, dtype=float), 0, 1)
    urdf = color_int(rgba[:3], "meshColor"), float(rgba[3])
    bvh = _bvh(geom)
    parts: list[MeshPart] | None = None
    if path is not None and path.suffix.lower() == ".dae" and not geom.overrideMaterial:
        read = read_colored_parts(path)
        if read is not None:
            read = [MeshPart(p.vertices * scale, p.faces, p.color, p.opacity) for p in read]
            # Only the box is compared: reading Pinocchio's triangles costs more than the file.
            if bvh is None or _same_box(read, np.asarray(bvh.vertices(), dtype=float)):
                parts = read
    if parts is None and bvh is not None:
        parts = [MeshPart(*_bvh_triangles(bvh), *urdf)]
    if parts is None and path is not None:  # a mesh Pinocchio did not load: the file's own
        read = read_colored_parts(path)
        if read is not None:
            vertices, faces = merged([(p.vertices, p.faces) for p in read])
            parts = [MeshPart(vertices * scale, faces, *urdf)]
    if parts is None:
        return None
    out = []
    for part in parts:
        vertices, faces = simplify(part.vertices, part.faces, cell)
        if len(faces):
            out.append(MeshPart(vertices, faces, part.color, part.opacity))
    return out or None

