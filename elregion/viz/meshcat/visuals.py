"""meshcat objects for the robot's URDF visuals: primitives as they are, meshes simplified.

A mesh visual becomes one flat-shaded mesh per colour (:mod:`elregion.viz.meshcat.meshes`), sent
as binary positions and a 16-bit index when its vertices allow it: no normals, no file embedded
for the viewer's loaders.
"""

from __future__ import annotations

import math
import uuid
import warnings
from typing import Any

import numpy as np
import pinocchio as pin

from elregion.viz.meshcat.colors import color_int
from elregion.viz.meshcat.geometry import rotation_x
from elregion.viz.meshcat.meshes import mesh_parts

__all__ = ["IndexedMeshGeometry", "visual_object"]


class IndexedMeshGeometry:
    """A three.js ``BufferGeometry`` of positions and a triangle index, nothing else.

    Like meshcat's ``TriangularMeshGeometry`` but with a 16-bit index when the vertices allow it
    (half the size). No normals are sent: the meshes are drawn flat-shaded.

    Args:
        vertices: Vertex positions [m], shape (v, 3); sent as float32.
        faces: Triangles as vertex indices, shape (f, 3).
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        self.uuid = str(uuid.uuid4())
        self.vertices = np.ascontiguousarray(vertices, dtype=np.float32)
        small = len(self.vertices) <= 0xFFFF
        self.faces = np.ascontiguousarray(faces, dtype=np.uint16 if small else np.uint32)

    def intrinsic_transform(self) -> np.ndarray:
        """Identity: the vertices are in the geometry's frame."""
        return np.eye(4)

    def lower_in_object(self, object_data: dict[str, Any]) -> str:
        """Add this geometry to a set_object payload and return its uuid."""
        import umsgpack

        # meshcat's msgpack extension codes of typed arrays: 0x14 Uint16, 0x16 Uint32, 0x17 Float32.
        index_type, index_code = (
            ("Uint16Array", 0x14) if self.faces.dtype == np.uint16 else ("Uint32Array", 0x16)
        )
        lowered = {
            "uuid": self.uuid,
            "type": "BufferGeometry",
            "data": {
                "attributes": {
                    "position": {
                        "itemSize": 3, "type": "Float32Array", "normalized": False,
                        "array": umsgpack.Ext(0x17, self.vertices.tobytes()),
                    },
                },
                "index": {
                    "itemSize": 1, "type": index_type, "normalized": False,
                    "array": umsgpack.Ext(index_code, self.faces.tobytes()),
                },
            },
        }
        object_data.setdefault("geometries", []).append(lowered)
        return self.uuid


def visual_object(
    geom: pin.GeometryObject, mc: Any, cell: float = 0.0
) -> tuple[Any, np.ndarray] | None:
    """The meshcat object(s) for one visual and their intrinsic transform (4, 4).

    Args:
        geom: A visual of the robot's visual model.
        mc: The meshcat package.
        cell: Side [m] of the cubes the meshes are simplified with (``<= 0``: not simplified).

    Returns:
        For a mesh, a list of flat-shaded meshcat meshes, one per colour, and the identity; for
        a box, sphere or cylinder, one meshcat mesh in the URDF colour and the transform from
        three.js's shape frame to URDF's; None (with a warning) for what meshcat cannot draw.

    Raises:
        ImportError: A mesh needs trimesh (or pycollada) and it is not installed.
    """
    mg = mc.geometry
    parts = mesh_parts(geom, cell)
    if parts:
        meshes = [
            mg.Mesh(
                IndexedMeshGeometry(part.vertices, part.faces),
                mg.MeshPhongMaterial(color=part.color, opacity=part.opacity,
                                     transparent=part.opacity < 1, flatShading=True),
            )
            for part in parts
        ]
        return meshes, np.eye(4)

    rgba = np.clip(np.asarray(geom.meshColor, dtype=float), 0, 1)
    opacity = float(rgba[3])
    material = mg.MeshPhongMaterial(
        color=color_int(rgba[:3], "meshColor"), opacity=opacity, transparent=opacity < 1
    )
    shape = geom.geometry
    kind = type(shape).__name__
    if kind == "Box":
        return mg.Mesh(mg.Box((2 * np.asarray(shape.halfSide)).tolist()), material), np.eye(4)
    if kind == "Sphere":
        return mg.Mesh(mg.Sphere(float(shape.radius)), material), np.eye(4)
    if kind == "Cylinder":
        cylinder = mg.Cylinder(2 * float(shape.halfLength), float(shape.radius))
        return mg.Mesh(cylinder, material), rotation_x(math.pi / 2)  # three.js: axis y, URDF: z
    warnings.warn(
        f"visual {geom.name!r} ({kind}) cannot be drawn by meshcat; it is left out", stacklevel=4
    )
    return None
