"""Mesh visuals of the HTML export: read through trimesh per colour, simplified on a grid."""

from __future__ import annotations

import importlib.util
import io
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from elregion import Robot
from elregion.viz.meshcat import meshes
from elregion.viz.meshcat.geometry import ball


def red_blue_png() -> bytes:
    """A 2x2 PNG: a red column and a blue one (the mean over the square: half red, half blue)."""
    from PIL import Image

    image = Image.new("RGB", (2, 2))
    image.putdata([(255, 0, 0), (0, 0, 255), (255, 0, 0), (0, 0, 255)])
    buffer = io.BytesIO()
    image.save(buffer, format="PNG")
    return buffer.getvalue()


def ur5_mesh(name: str) -> Path:
    from example_robot_data import getModelPath

    folder = Path(getModelPath("ur_description/urdf/ur5_robot.urdf"))
    return folder / "ur_description/meshes/ur5/visual" / name


def local(element: ET.Element) -> str:
    return element.tag.rpartition("}")[2]


def textured_square(unit: float, texture: str, image: bytes | None) -> str:
    """A Collada file of one unit square (two triangles) with a textured material."""
    if image is not None:
        Path(texture).write_bytes(image)
    return f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="u" meter="{unit}"/><up_axis>Z_UP</up_axis></asset>
  <library_images><image id="tex"><init_from>{Path(texture).name}</init_from></image>
  </library_images>
  <library_effects><effect id="fx"><profile_COMMON>
    <newparam sid="surf"><surface type="2D"><init_from>tex</init_from></surface></newparam>
    <newparam sid="samp"><sampler2D><source>surf</source></sampler2D></newparam>
    <technique sid="common"><lambert><diffuse><texture texture="samp" texcoord="uv0"/></diffuse>
    </lambert></technique></profile_COMMON></effect></library_effects>
  <library_materials><material id="mat"><instance_effect url="#fx"/></material>
  </library_materials>
  <library_geometries><geometry id="sq"><mesh>
    <source id="pos"><float_array id="pos-a" count="12">0 0 0 1 0 0 1 1 0 0 1 0</float_array>
      <technique_common><accessor source="#pos-a" count="4" stride="3"><param name="X"
      type="float"/><param name="Y" type="float"/><param name="Z" type="float"/></accessor>
      </technique_common></source>
    <source id="uv"><float_array id="uv-a" count="8">0 0 1 0 1 1 0 1</float_array>
      <technique_common><accessor source="#uv-a" count="4" stride="2"><param name="S"
      type="float"/><param name="T" type="float"/></accessor></technique_common></source>
    <vertices id="vtx"><input semantic="POSITION" source="#pos"/></vertices>
    <triangles material="m" count="2"><input semantic="VERTEX" source="#vtx" offset="0"/>
      <input semantic="TEXCOORD" source="#uv" offset="1" set="0"/>
      <p>0 0 1 1 2 2 0 0 2 2 3 3</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="scene"><node id="n">
    <instance_geometry url="#sq"><bind_material><technique_common>
      <instance_material symbol="m" target="#mat"/></technique_common></bind_material>
    </instance_geometry></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
"""


# ----------------------------------------------------------------------------- reading
@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_collada_reader_matches_the_mesh_pinocchio_loaded(name: str, tmp_path: Path) -> None:
    robot = Robot.from_name(name)
    for geom in robot.visual_model().geometryObjects:
        parts = meshes.read_colored_parts(geom.meshPath)
        assert parts is not None, geom.name
        loaded = np.asarray(geom.geometry.vertices())
        read = np.vstack([p.vertices for p in parts]) * np.asarray(geom.meshScale)
        np.testing.assert_allclose(read.min(axis=0), loaded.min(axis=0), atol=1e-6)
        np.testing.assert_allclose(read.max(axis=0), loaded.max(axis=0), atol=1e-6)
        count = sum(len(p.faces) for p in parts)  # assimp drops a few degenerate triangles
        assert geom.geometry.num_tris <= count <= 1.001 * geom.geometry.num_tris
    broken = tmp_path / "broken.dae"
    broken.write_text("not xml <")
    assert meshes.read_colored_parts(broken) is None


def test_every_material_of_a_collada_file_is_a_part_of_its_colour() -> None:
    path = ur5_mesh("wrist1.dae")
    root = ET.parse(path).getroot()
    ids = {e.get("id"): e for e in root.iter() if e.get("id")}
    bound = {m.get("symbol"): ids[m.get("target", "")[1:]]
             for m in root.iter() if local(m) == "instance_material"}
    expected: dict[int, int] = {}
    for tri in (e for e in root.iter() if local(e) == "triangles"):
        material = bound[tri.get("material")]
        url = next(c for c in material if local(c) == "instance_effect").get("url", "")
        diffuse = next(e for e in ids[url[1:]].iter() if local(e) == "diffuse")
        rgb = [float(v) for v in next(iter(diffuse)).text.split()[:3]]
        color = sum(int(round(255 * c)) << s for c, s in zip(rgb, (16, 8, 0)))
        expected[color] = expected.get(color, 0) + int(tri.get("count", "0"))
    assert len(expected) == 3  # three materials: the housing, its ring, the blue cap
    parts = meshes.read_colored_parts(path)
    assert parts is not None
    assert {p.color: len(p.faces) for p in parts} == expected
    assert all(p.opacity == 1.0 for p in parts)


def test_a_textured_material_is_drawn_in_its_texture_mean_colour(tmp_path: Path) -> None:
    texture = tmp_path / "red_blue.png"
    path = tmp_path / "square.dae"
    path.write_text(textured_square(1.0, str(texture), red_blue_png()))
    (part,) = meshes.read_colored_parts(path) or []
    r, g, b = (part.color >> 16) & 0xFF, (part.color >> 8) & 0xFF, part.color & 0xFF
    assert abs(r - 128) <= 1 and g == 0 and abs(b - 128) <= 1  # half red, half blue
    assert len(part.faces) == 2
    # A texture that is missing leaves the material's own (white) colour, not a failure.
    texture.unlink()
    (part,) = meshes.read_colored_parts(path) or []
    assert part.color == 0xFFFFFF


def test_the_file_unit_is_applied(tmp_path: Path) -> None:
    path = tmp_path / "square_mm.dae"
    path.write_text(textured_square(0.001, str(tmp_path / "t.png"), red_blue_png()))
    (part,) = meshes.read_colored_parts(path) or []
    np.testing.assert_allclose(part.vertices.max(axis=0) - part.vertices.min(axis=0),
                               [0.001, 0.001, 0.0], atol=1e-15)


def test_a_missing_collada_reader_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    find_spec = importlib.util.find_spec

    def without_collada(name: str, *args: object) -> object:
        return None if name == "collada" else find_spec(name, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(importlib.util, "find_spec", without_collada)
    with pytest.raises(ImportError, match=r"pip install 'elregion\[viz\]'"):
        meshes.read_colored_parts(ur5_mesh("wrist1.dae"))


def test_mesh_parts_keep_the_collada_colours_and_simplify_each() -> None:
    ur5 = Robot.from_name("ur5")
    (geom,) = [g for g in ur5.visual_model().geometryObjects if g.name.startswith("wrist_1")]
    read = meshes.read_colored_parts(geom.meshPath)
    parts = meshes.mesh_parts(geom, 0.003)
    assert read is not None and parts is not None
    assert sorted(p.color for p in parts) == sorted(p.color for p in read)
    for part in parts:
        (original,) = [p for p in read if p.color == part.color]
        assert len(part.faces) < len(original.faces)
        assert part.faces.max() < len(part.vertices)


# ----------------------------------------------------------------------------- simplification
def test_vertex_clustering_keeps_the_shape_to_a_cell() -> None:
    vertices, faces = ball(np.zeros(3), 0.1, 96)
    cell = 0.01
    v, f = meshes.simplify(vertices, faces, cell)
    assert len(f) < 0.5 * len(faces) and len(v) < 0.5 * len(vertices)
    radius = np.linalg.norm(v, axis=1)
    assert np.all(radius <= 0.1 + 1e-12) and np.all(radius > 0.1 - cell)
    assert np.all((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2]))
    assert len(np.unique(np.sort(f, axis=1), axis=0)) == len(f)  # no triangle twice
    assert set(np.unique(f)) == set(range(len(v)))  # no unused vertex
    # Without a cell nothing is merged: every triangle and vertex stays, in its place.
    v0, f0 = meshes.simplify(vertices, faces, 0.0)
    assert len(f0) == len(faces) and len(v0) == len(vertices)

    def corners(v: np.ndarray, f: np.ndarray) -> set[tuple]:
        return {tuple(sorted(map(tuple, np.round(tri, 12)))) for tri in v[f]}

    assert corners(v0, f0) == corners(vertices, faces)


def test_clustering_keeps_a_back_face_and_drops_a_repeat() -> None:
    vertices = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    faces = np.array([[0, 1, 2], [1, 2, 0], [0, 2, 1]])  # a triangle, itself rotated, reversed
    v, f = meshes.simplify(vertices, faces, 0.0)
    assert len(v) == 3 and len(f) == 2
    normals = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    assert sorted(normals[:, 2]) == [-1.0, 1.0]  # both sides, once each
