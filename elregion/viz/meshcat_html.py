"""A self-contained Meshcat HTML animation of a robot run, exported headless.

:func:`export_html` draws the robot's URDF visuals, the actual and desired tool paths and the
singular regions, animates the robot over the whole run and writes one HTML file that opens
offline in any browser (the viewer's JavaScript and every mesh are embedded; nothing is fetched).

How it works (DESIGN.md §7):

- A meshcat ``zmqserver`` is started as a child process bound to loopback on free ports; the scene
  is sent to it and ``static_html()`` asks it for the page. No browser is involved: nothing here
  waits for one (``capture_image()`` would wait forever). The child is killed on every exit path
  (normal return, exception, ``KeyboardInterrupt``), is told by the kernel to die with its parent
  on Linux, and is also registered with :mod:`atexit`.
- The animation holds transforms only, never geometry per frame (Drake #23206): one node per
  moving link carries a position and a quaternion track sampled at ``fps``; the link's geometries
  are static children of that node. A 20 s run of the two-link exoskeleton at 30 fps adds about
  0.17 MB to the ~0.85 MB viewer bundle (1.1 MB in all).
- Mesh files are not embedded as they are (a UR5's Collada files are 6.7 MB, a Panda's 10.6 MB,
  a third more in base64): each mesh is read (Collada with its materials' colours, anything else
  as Pinocchio loaded it), simplified by vertex clustering on a grid of about 1/500 of the
  drawing's size (about a pixel at the framed view), and sent as binary positions and a 16-bit
  index, one flat-shaded geometry per colour. A 20 s UR5 run is then about 2 MB, a Panda's
  2.6 MB. Only a textured Collada file is still embedded whole, for the viewer's loader.
- The viewer's orbit controls always look at the world origin and meshcat 0.3.2 has no command to
  move that target, so the scene is framed by translating the whole drawing by minus the centre of
  its bounding box and placing the camera on the far side of it; the robot base is then not at
  the viewer's origin, which is invisible to a user.
"""

from __future__ import annotations

import atexit
import base64
import contextlib
import copy
import html
import importlib.util
import math
import mimetypes
import os
import re
import select
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
import uuid
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from elregion.exceptions import InvalidOutputPath, InvalidParameter

if TYPE_CHECKING:
    from elregion.robot import Robot

__all__ = ["RegionShape", "RegionTrace", "export_html"]

#: Colours of the actual (solid) and desired (dashed) tool paths, 0xRRGGBB.
ACTUAL_PATH_COLOR = 0xD62728
DESIRED_PATH_COLOR = 0x2CA02C
#: Paths are thinned to at most this many points (the desired path to as many dash ends).
MAX_PATH_POINTS = 3000
_FOV_DEG = 40.0  # vertical field of view of the camera [deg]
_ASPECT = 4.0 / 3.0  # window aspect ratio assumed when framing (wider windows show more)
_FILL = 0.9  # fraction of the view the drawing's bounding box should fill
_VIEW_3D = np.array([1.0, 0.7, 0.55])  # direction from the target to the camera for 3-D robots
#: Mesh visuals are simplified with cubes of this side, as a fraction of the diagonal of the
#: drawing's bounding box (1/500: about 3 mm for a UR5 or a Panda, 1 px at the framed size).
_MESH_CELL = 1.0 / 500.0
_MAX_FRAMES = 100_000  # animation keys per track (about 30 MB of animation per link)
_START_TIMEOUT = 30.0  # [s] for the meshcat server to start
_REPLY_TIMEOUT = 120.0  # [s] for the server to answer one command
_SERVER_MARKER = "elregion-meshcat-zmqserver"  # in the child's argv, to recognise it
_BLANK_PNG = (
    "data:image/png;base64,iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8"
    "/5+hHgAHggJ/PchI7wAAAABJRU5ErkJggg=="
)

# Runs in the child process. It starts meshcat's own server (meshcat.servers.zmqserver.main) with
# three changes: the HTTP file server listens on 127.0.0.1 only (meshcat 0.3.2 binds it to every
# interface), the child asks the kernel to kill it when its parent dies (Linux prctl), so even a
# SIGKILLed exporter leaves no server behind, and IPython is not imported.
_LAUNCHER = r"""
import ctypes, os, signal, socket, sys, types
zmq_url, parent = sys.argv[1], int(sys.argv[2])
try:
    ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
except (AttributeError, OSError):
    pass
if os.getppid() != parent:
    sys.exit(3)
# meshcat/__init__ imports IPython.display for notebook output, which the server never uses;
# a stand-in halves the start-up time (0.67 -> 0.32 s).
display = types.ModuleType("IPython.display")
display.HTML = None
sys.modules.setdefault("IPython", types.ModuleType("IPython"))
sys.modules.setdefault("IPython.display", display)
import tornado.web
import meshcat.servers.zmqserver as zmqserver
_listen = tornado.web.Application.listen
def _listen_loopback(self, port, address="127.0.0.1", **kwargs):
    return _listen(self, port, address, **kwargs)
tornado.web.Application.listen = _listen_loopback
with socket.socket() as s:
    s.bind(("127.0.0.1", 0))
    zmqserver.DEFAULT_FILESERVER_PORT = s.getsockname()[1]
sys.argv = [sys.argv[0], "--zmq-url", zmq_url]
zmqserver.main()
"""


# ----------------------------------------------------------------------------- regions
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
        center = _vector3(self.center, "RegionShape.center")
        normal = None
        if self.normal is not None:
            n = np.array(_vector3(self.normal, "RegionShape.normal"))
            length = float(np.linalg.norm(n))
            if length < 1e-12:
                raise InvalidParameter("RegionShape.normal", self.normal, "a non-zero 3-vector")
            normal = tuple(float(v) for v in n / length)
        r_inner = _finite_float(self.r_inner, "RegionShape.r_inner")
        r_outer = _finite_float(self.r_outer, "RegionShape.r_outer")
        if r_inner < 0 or r_outer <= r_inner:
            raise InvalidParameter(
                "RegionShape radii", (r_inner, r_outer), "0 <= r_inner < r_outer [m]"
            )
        opacity = _finite_float(self.opacity, "RegionShape.opacity")
        if not 0.0 <= opacity <= 1.0:
            raise InvalidParameter("RegionShape.opacity", self.opacity, "a number in [0, 1]")
        if not isinstance(self.label, str) or not self.label.strip():
            raise InvalidParameter("RegionShape.label", self.label, "a non-empty string")
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "normal", normal)
        object.__setattr__(self, "r_inner", r_inner)
        object.__setattr__(self, "r_outer", r_outer)
        object.__setattr__(self, "color", _color_int(self.color, "RegionShape.color"))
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
        radius = _finite_float(self.radius, "RegionTrace.radius")
        if radius <= 0:
            raise InvalidParameter("RegionTrace.radius", self.radius, "a radius > 0 [m]")
        opacity = _finite_float(self.opacity, "RegionTrace.opacity")
        if not 0.0 <= opacity <= 1.0:
            raise InvalidParameter("RegionTrace.opacity", self.opacity, "a number in [0, 1]")
        if not isinstance(self.label, str) or not self.label.strip():
            raise InvalidParameter("RegionTrace.label", self.label, "a non-empty string")
        for p in (*paths, marks):
            p.setflags(write=False)
        object.__setattr__(self, "paths", paths)
        object.__setattr__(self, "marks", marks)
        object.__setattr__(self, "radius", radius)
        object.__setattr__(self, "color", _color_int(self.color, "RegionTrace.color"))
        object.__setattr__(self, "opacity", opacity)


def _finite_float(value: object, name: str) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as e:
        raise InvalidParameter(name, value, "a finite number") from e
    if not math.isfinite(x):
        raise InvalidParameter(name, value, "a finite number")
    return x


def _vector3(value: object, name: str) -> tuple[float, float, float]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidParameter(name, value, "3 finite numbers") from e
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InvalidParameter(name, value, "3 finite numbers")
    return float(arr[0]), float(arr[1]), float(arr[2])


def _color_int(value: object, name: str) -> int:
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        if 0 <= int(value) <= 0xFFFFFF:
            return int(value)
        raise InvalidParameter(name, value, "an int 0xRRGGBB or three floats in [0, 1]")
    try:
        rgb = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidParameter(name, value, "an int 0xRRGGBB or three floats in [0, 1]") from e
    if rgb.shape != (3,) or not np.all((rgb >= 0) & (rgb <= 1)):
        raise InvalidParameter(name, value, "an int 0xRRGGBB or three floats in [0, 1]")
    r, g, b = (int(round(255 * c)) for c in rgb)
    return (r << 16) | (g << 8) | b


def _shade(color: int, factor: float) -> int:
    """``color`` with each channel multiplied by ``factor`` (< 1 darkens)."""
    channels = [(color >> s) & 0xFF for s in (16, 8, 0)]
    r, g, b = (min(255, int(round(c * factor))) for c in channels)
    return (r << 16) | (g << 8) | b


# ----------------------------------------------------------------------------- public function
def export_html(
    robot: Robot,
    t: np.ndarray,
    q: np.ndarray,
    out_path: str | os.PathLike[str],
    *,
    tool_path: np.ndarray | None = None,
    desired_path: np.ndarray | None = None,
    regions: Sequence[RegionShape | RegionTrace] = (),
    fps: float = 30.0,
    title: str = "elregion",
) -> Path:
    """Write a self-contained HTML animation of a robot run.

    The robot's URDF visuals are animated over the whole run at ``fps`` frames per second (the
    joint positions are linearly interpolated to the frame times); the animation starts when the
    page opens and loops. The actual tool path is drawn as a solid line
    (:data:`ACTUAL_PATH_COLOR`), the desired one dashed (:data:`DESIRED_PATH_COLOR`), each
    thinned to at most :data:`MAX_PATH_POINTS` points (a path of one point is marked by a dot),
    and each region as a translucent band or shell with its boundary circles
    (:class:`RegionShape`) or as a tube along the stretches of a run inside it with a ball at its
    marks (:class:`RegionTrace`). The camera is set so that robot, paths and regions fill the
    view; a planar robot (a position task with two translational axes, or regions sharing one
    normal) is seen along its plane's normal. A legend in the top-left corner names the colours.

    The file is written atomically (a temporary file in the same folder, then renamed), so a
    failure leaves no partial file. Size: about 0.9 MB for the viewer, plus the simplified meshes
    (0.5 MB for a UR5, 1.2 MB for a Panda; see the module docstring), plus about 0.2 KB per
    frame and moving link.

    Args:
        robot: The robot; its reduced model and visual model are drawn.
        t: Sample times [s], shape (k,), strictly increasing.
        q: Joint positions [rad or m], shape (k, robot.n).
        out_path: HTML file to write; its folder must exist and be writable.
        tool_path: Actual tool positions in the world [m], shape (m, 3), m >= 1 (usually k).
        desired_path: Desired tool positions in the world [m], shape (m, 3), m >= 1.
        regions: Regions to draw (:class:`RegionShape` or :class:`RegionTrace`).
        fps: Animation frame rate [1/s], in (0, 240]; at least 25 for smooth playback.
        title: Page title and legend heading.

    Returns:
        The absolute path of the written file.

    Raises:
        InvalidOutputPath: The output folder is missing or not writable, or the path is a folder
            (checked before anything is started), or the file cannot be written.
        InvalidParameter: ``t``, ``q``, a path, a region, ``fps`` or ``title`` is malformed.
        ImportError: meshcat is not installed.
        RuntimeError: The meshcat server did not start or stopped answering.
    """
    out = _check_output_path(out_path)
    t_arr, q_arr = _check_run(robot, t, q)
    actual = _check_points(tool_path, "tool_path")
    desired = _check_points(desired_path, "desired_path")
    shapes = _check_regions(regions)
    fps = _finite_float(fps, "fps")
    if not 0.0 < fps <= 240.0:
        raise InvalidParameter("fps", fps, "a frame rate in (0, 240] [1/s]")
    if not isinstance(title, str):
        raise InvalidParameter("title", title, "a string")

    keys, times = _frame_keys(t_arr, fps)
    if len(keys) > _MAX_FRAMES:
        raise InvalidParameter(
            "fps", fps, f"a lower frame rate: {t_arr[-1] - t_arr[0]:.4g} s at {fps:g} fps would "
            f"need {len(keys)} frames, more than {_MAX_FRAMES}"
        )
    q_frames = np.column_stack([np.interp(times, t_arr, q_arr[:, j]) for j in range(robot.n)])
    geom_model = robot.visual_model()
    links = _link_tracks(robot.model, geom_model, q_frames)
    spheres = _content_spheres(robot.model, geom_model, q_frames, actual, desired, shapes)
    view, planar = _view_direction(robot, shapes)
    framing = _frame_camera(spheres, view)

    with _MeshcatServer() as server:  # the server boots while meshcat is imported here
        mc = _import_meshcat()
        vis = mc.Visualizer(window=server.connect())
        _draw_scene(
            vis, mc, robot.model, geom_model, links, actual, desired, shapes, framing, planar
        )
        _set_animation(vis, mc, links, keys, fps)
        page = vis.static_html()
    page = _finish_page(page, title, actual is not None, desired is not None, shapes)
    _write_atomic(out, page.encode("utf-8"))
    return out


# ----------------------------------------------------------------------------- input checks
def _check_output_path(out_path: str | os.PathLike[str]) -> Path:
    try:
        out = Path(os.fspath(out_path)).expanduser().absolute()
    except TypeError as e:
        raise InvalidOutputPath(f"output path must be a path, not {out_path!r}") from e
    if out.is_dir():
        raise InvalidOutputPath(f"output path {out} is a folder; give a file name in it")
    folder = out.parent
    if not folder.exists():
        raise InvalidOutputPath(f"output folder does not exist: {folder}")
    if not folder.is_dir():
        raise InvalidOutputPath(f"output folder is not a folder: {folder}")
    try:  # a real write is the only reliable test (read-only mounts, ACLs, root)
        fd, probe = tempfile.mkstemp(dir=folder, prefix=f".{out.name}.", suffix=".probe")
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise InvalidOutputPath(f"output folder is not writable: {folder} ({e.strerror})") from e
    return out


def _check_run(robot: Robot, t: object, q: object) -> tuple[np.ndarray, np.ndarray]:
    try:
        t_arr = np.asarray(t, dtype=float)
        q_arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidParameter("t, q", (t, q), "numeric arrays of shapes (k,), (k, n)") from e
    if t_arr.ndim != 1 or t_arr.size < 1 or not np.all(np.isfinite(t_arr)):
        raise InvalidParameter("t", t_arr.shape, "finite sample times [s] of shape (k,), k >= 1")
    if np.any(np.diff(t_arr) <= 0):
        raise InvalidParameter("t", "non-increasing times", "strictly increasing times [s]")
    if q_arr.ndim == 1 and robot.n == 1:
        q_arr = q_arr[:, None]
    if q_arr.shape != (t_arr.size, robot.n):
        raise InvalidParameter(
            "q", q_arr.shape, f"shape ({t_arr.size}, {robot.n}): one row per time, one column "
            f"per joint {robot.joint_names}"
        )
    if not np.all(np.isfinite(q_arr)):
        raise InvalidParameter("q", "non-finite values", "finite joint positions")
    return t_arr, q_arr


def _check_points(points: object, name: str) -> np.ndarray | None:
    if points is None:
        return None
    try:
        arr = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidParameter(name, points, "positions [m] of shape (m, 3)") from e
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1:
        raise InvalidParameter(name, arr.shape, "positions [m] of shape (m, 3) with m >= 1")
    if not np.all(np.isfinite(arr)):
        raise InvalidParameter(name, "non-finite values", "finite positions [m]")
    return arr


def _check_regions(regions: object) -> list[RegionShape | RegionTrace]:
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


# ----------------------------------------------------------------------------- kinematics
@dataclass(frozen=True)
class _LinkTrack:
    """World poses of one moving link (joint frame) at the frame times."""

    joint_id: int
    name: str
    positions: np.ndarray  # (F, 3) [m]
    quaternions: np.ndarray  # (F, 4), (x, y, z, w) as three.js wants, sign-continuous


def _frame_keys(t: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Animation keys [frames] (F,) and their times [s] (F,); the last key is the last sample."""
    span = (t[-1] - t[0]) * fps
    keys = np.arange(math.floor(span + 1e-9) + 1, dtype=float)
    if span - keys[-1] > 1e-6:
        keys = np.append(keys, span)
    return keys, t[0] + keys / fps


def _link_names(model: pin.Model) -> dict[int, str]:
    """Scene node name per joint id: the link the joint moves (its first body frame)."""
    names: dict[int, str] = {}
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint not in names:
            names[frame.parentJoint] = _node_name(frame.name)
    for j in range(model.njoints):
        names.setdefault(j, _node_name(model.names[j]))
    return names


def _node_name(name: str) -> str:
    """A scene-path element: meshcat splits paths at '/'."""
    return re.sub(r"[/\s]+", "_", name) or "_"


def _link_tracks(
    model: pin.Model, geom_model: pin.GeometryModel, q_frames: np.ndarray
) -> list[_LinkTrack]:
    joints = sorted({g.parentJoint for g in geom_model.geometryObjects if g.parentJoint > 0})
    names = _link_names(model)
    data = model.createData()
    n_frames = q_frames.shape[0]
    pos = np.zeros((len(joints), n_frames, 3))
    quat = np.zeros((len(joints), n_frames, 4))
    for f, qf in enumerate(q_frames):
        pin.forwardKinematics(model, data, qf)
        for i, j in enumerate(joints):
            placement = data.oMi[j]
            pos[i, f] = placement.translation
            quat[i, f] = pin.Quaternion(placement.rotation).coeffs()  # (x, y, z, w)
    # q and -q are one rotation; keep neighbours on the same side so interpolation is short.
    for i in range(len(joints)):
        flips = np.einsum("fk,fk->f", quat[i, 1:], quat[i, :-1]) < 0
        sign = np.concatenate([[1.0], np.cumprod(np.where(flips, -1.0, 1.0))])
        quat[i] *= sign[:, None]
    return [_LinkTrack(j, names[j], pos[i], quat[i]) for i, j in enumerate(joints)]


def _local_aabb_sphere(geom: pin.GeometryObject) -> tuple[np.ndarray, float] | None:
    """Centre (3,) and radius [m] of a sphere around a geometry, in the geometry's frame."""
    try:  # Pinocchio's meshes are loaded with their URDF scale applied
        shape = geom.geometry
        shape.computeLocalAABB()
        return np.asarray(shape.aabb_center, dtype=float), float(shape.aabb_radius)
    except (AttributeError, RuntimeError):
        return None


def _content_spheres(
    model: pin.Model,
    geom_model: pin.GeometryModel,
    q_frames: np.ndarray,
    actual: np.ndarray | None,
    desired: np.ndarray | None,
    regions: list[RegionShape | RegionTrace],
) -> list[tuple[np.ndarray, float]]:
    """Spheres (centre [m] (3,), radius [m]) that enclose everything drawn over the run."""
    spheres: list[tuple[np.ndarray, float]] = []
    data = model.createData()
    geom_data = geom_model.createData()
    local = [_local_aabb_sphere(g) for g in geom_model.geometryObjects]
    picks = np.unique(np.linspace(0, q_frames.shape[0] - 1, 60).round().astype(int))
    for f in picks:
        pin.forwardKinematics(model, data, q_frames[f])
        pin.updateGeometryPlacements(model, data, geom_model, geom_data)
        for g, sphere in enumerate(local):
            if sphere is not None:
                spheres.append((geom_data.oMg[g].act(sphere[0]), sphere[1]))
        spheres.extend((data.oMi[j].translation.copy(), 0.0) for j in range(model.njoints))
    for path in (actual, desired):
        if path is not None:
            spheres.extend((p, 0.0) for p in _thin(path, 400))
    for region in regions:
        if isinstance(region, RegionTrace):
            spheres.extend((p, region.radius) for path in region.paths for p in _thin(path, 400))
            spheres.extend((p, 2 * region.radius) for p in region.marks)
            continue
        c = np.array(region.center)
        if region.normal is None:
            spheres.append((c, region.r_outer))
        else:
            ring = _circle(c, np.array(region.normal), region.r_outer, 32)
            spheres.extend((p, 0.0) for p in ring)
    return spheres


def _view_direction(
    robot: Robot, regions: list[RegionShape | RegionTrace]
) -> tuple[np.ndarray, bool]:
    """Unit direction from the camera to the target, shape (3,), and whether the robot is planar.

    A planar robot is seen along its plane's normal, with x (or y) to the right and z up;
    otherwise from the front-right and above.
    """
    normal = None
    task = robot.task
    if task.kind == "position" and task.dim == 2:
        rows = task.selection[:, :3]
        normal = np.cross(rows[0], rows[1])
    elif regions and all(isinstance(r, RegionShape) and r.normal is not None for r in regions):
        normals = np.array([r.normal for r in regions if isinstance(r, RegionShape)])
        if np.all(np.abs(normals @ normals[0]) > 1 - 1e-9):
            normal = normals[0]
    if normal is None:
        return -_VIEW_3D / np.linalg.norm(_VIEW_3D), False
    v = normal / np.linalg.norm(normal)
    if abs(v[2]) > 0.99:  # a horizontal plane: look down, tilted so the orbit has an up vector
        return np.array([0.0, 0.08, -1.0]) / np.hypot(0.08, 1.0), True
    right = np.cross(v, [0.0, 0.0, 1.0])
    return (v if right[np.argmax(np.abs(right))] > 0 else -v), True


def _camera_basis(view: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    up = np.array([0.0, 0.0, 1.0])
    right = np.cross(view, up)
    right /= np.linalg.norm(right)
    return right, np.cross(right, view)


@dataclass(frozen=True)
class _Framing:
    """Where the drawing is and where the camera looks from (world coordinates [m])."""

    lo: np.ndarray  # (3,) lower corner of the drawing's bounding box
    hi: np.ndarray  # (3,) upper corner
    center: np.ndarray  # (3,) centre of the box, put at the viewer's origin
    camera: np.ndarray  # (3,) camera position relative to the centre


def _frame_camera(spheres: list[tuple[np.ndarray, float]], view: np.ndarray) -> _Framing:
    """Bounding box of the drawing and a camera position that makes it fill the view."""
    centers = np.array([c for c, _ in spheres])
    radii = np.array([r for _, r in spheres])
    lo = np.min(centers - radii[:, None], axis=0)
    hi = np.max(centers + radii[:, None], axis=0)
    center = 0.5 * (lo + hi)
    right, up = _camera_basis(view)
    rel = centers - center
    tan_v = math.tan(math.radians(_FOV_DEG) / 2) * _FILL
    # A sphere at depth d + s (s = rel . view) fits when |rel . up| + r <= (d + s) tan_v, and the
    # same across with the aspect ratio.
    need_v = (np.abs(rel @ up) + radii) / tan_v - rel @ view
    need_h = (np.abs(rel @ right) + radii) / (tan_v * _ASPECT) - rel @ view
    dist = max(float(np.max(need_v)), float(np.max(need_h)), 0.05)
    return _Framing(lo, hi, center, -dist * view)


def _nice_step(span: float) -> float:
    """A round grid spacing [m] (1, 2, 2.5 or 5 times a power of ten) near ``span``."""
    power = 10.0 ** math.floor(math.log10(span))
    return power * min((1.0, 2.0, 2.5, 5.0, 10.0), key=lambda m: abs(m * power - span))


def _floor_grid(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Segment ends (2 m, 3) [m] of a square floor grid under the drawing.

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


# ----------------------------------------------------------------------------- meshcat server
def _import_meshcat() -> Any:
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
    except ImportError as e:  # pragma: no cover - meshcat is a dependency
        raise ImportError("the HTML export needs meshcat: pip install 'meshcat>=0.3.2'") from e
    return meshcat


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _ZmqWindow:
    """The part of meshcat's ``ViewerWindow`` that the export uses, with timeouts.

    meshcat's own window blocks forever on a dead server and prints the viewer URL; this one
    raises ``RuntimeError`` when the server process has exited or after ``timeout`` seconds
    without an answer, and prints nothing.
    """

    def __init__(self, zmq_url: str, timeout: float, alive: Callable[[], bool]) -> None:
        import zmq

        self._zmq = zmq
        self._context = zmq.Context()
        self._socket = self._context.socket(zmq.REQ)
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.setsockopt(zmq.SNDTIMEO, int(timeout * 1000))
        self._socket.connect(zmq_url)
        self._timeout = timeout
        self._alive = alive

    def _reply(self) -> bytes:
        deadline = time.monotonic() + self._timeout
        while not self._socket.poll(200):  # short polls: Ctrl-C and a dead server are seen
            if not self._alive():
                raise RuntimeError("the meshcat server exited while building the scene")
            if time.monotonic() > deadline:
                raise RuntimeError(f"the meshcat server did not answer within {self._timeout:g} s")
        return bytes(self._socket.recv())

    def send(self, command: Any) -> None:
        """Send one meshcat command (an object with ``lower()``) and wait for the server's ok."""
        import umsgpack

        data = command.lower()
        self._socket.send_multipart(
            [data["type"].encode("utf-8"), data["path"].encode("utf-8"), umsgpack.packb(data)]
        )
        reply = self._reply()
        if reply != b"ok":
            raise RuntimeError(f"the meshcat server refused {data['type']!r}: {reply[:200]!r}")

    def get_scene(self) -> str:
        """The static HTML page of the scene, as ``Visualizer.static_html()`` asks for it."""
        self._socket.send(b"get_scene")
        return self._reply().decode("utf-8")

    def close(self) -> None:
        """Close the socket and its context (no lingering messages)."""
        self._socket.close(linger=0)
        self._context.term()


class _MeshcatServer:
    """meshcat's zmq server in a child process, for the duration of a ``with`` block.

    The child runs ``meshcat.servers.zmqserver`` bound to 127.0.0.1 on free ports, in its own
    session (so a Ctrl-C in the terminal reaches only this process, which then kills it). It is
    SIGKILLed with its whole process group when the block is left for any reason, at interpreter
    exit if that has not happened, and by the kernel if this process dies (Linux).
    """

    def __init__(self, start_timeout: float = _START_TIMEOUT) -> None:
        self._start_timeout = start_timeout
        self._proc: subprocess.Popen[bytes] | None = None
        self._stderr: Any = None
        self._zmq_url = ""
        self.window: _ZmqWindow | None = None

    def __enter__(self) -> _MeshcatServer:
        try:
            self._launch()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.stop()

    def _launch(self) -> None:
        """Start the child without waiting: it boots while the caller imports meshcat."""
        spec = importlib.util.find_spec("meshcat")  # locates meshcat without importing it
        if spec is None or spec.origin is None:  # pragma: no cover - meshcat is a dependency
            raise ImportError("the HTML export needs meshcat: pip install 'meshcat>=0.3.2'")
        env = dict(os.environ)
        site = str(Path(spec.origin).resolve().parents[1])
        env["PYTHONPATH"] = os.pathsep.join(p for p in (site, env.get("PYTHONPATH")) if p)
        self._zmq_url = f"tcp://127.0.0.1:{_free_port()}"
        self._stderr = tempfile.TemporaryFile()
        atexit.register(self.stop)
        args = [sys.executable, "-u", "-c", _LAUNCHER, self._zmq_url, str(os.getpid())]
        self._proc = subprocess.Popen(
            [*args, _SERVER_MARKER],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=self._stderr,
            env=env,
            start_new_session=True,
        )

    def connect(self) -> _ZmqWindow:
        """Wait until the server listens and connect to it.

        A free port can be taken between probing and binding: then the server is started again
        on another one (three attempts).

        Raises:
            RuntimeError: The server exited or did not start within the timeout.
        """
        for attempt in range(3):
            if self._wait_ready():
                self.window = _ZmqWindow(self._zmq_url, _REPLY_TIMEOUT, self._alive)
                return self.window
            error = self._stderr_tail()
            self.stop()
            if "Address already in use" not in error or attempt == 2:
                raise RuntimeError(f"the meshcat server did not start: {error or 'no output'}")
            self._launch()
        raise AssertionError("unreachable")  # pragma: no cover

    def _alive(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    def _wait_ready(self) -> bool:
        """Wait for the server's ``zmq_url=`` line; False if it exits or takes too long."""
        if self._proc is None or self._proc.stdout is None:
            return False
        out = self._proc.stdout.fileno()
        deadline = time.monotonic() + self._start_timeout
        seen = b""
        while b"zmq_url=" not in seen:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            ready, _, _ = select.select([out], [], [], remaining)
            if ready:
                chunk = os.read(out, 4096)
                if not chunk:  # EOF: the server exited
                    return False
                seen += chunk
        return True

    def _stderr_tail(self) -> str:
        if self._stderr is None:
            return ""
        self._stderr.seek(0)
        lines = self._stderr.read().decode("utf-8", "replace").strip().splitlines()
        return lines[-1] if lines else ""

    def stop(self) -> None:
        """Kill the server and its process group; safe to call more than once."""
        window, self.window = self.window, None
        if window is not None:
            with contextlib.suppress(Exception):
                window.close()
        proc, self._proc = self._proc, None
        if proc is not None:
            # SIGKILL first: the server holds nothing worth a graceful stop, and a second
            # KeyboardInterrupt during a polite wait must not leave it running.
            with contextlib.suppress(ProcessLookupError, PermissionError):
                if hasattr(os, "killpg"):
                    os.killpg(proc.pid, signal.SIGKILL)
                else:  # pragma: no cover - Windows
                    proc.kill()
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=10)
            if proc.stdout is not None:
                proc.stdout.close()
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None
        atexit.unregister(self.stop)


# ----------------------------------------------------------------------------- scene content
class _MeshFileGeometry:
    """A mesh file embedded in the scene (``_meshfile_geometry``; coloured by our material).

    meshcat 0.3.2's ``MeshGeometry`` lowers to the deprecated ``_meshfile`` type, which makes the
    viewer log a warning per mesh, and its ``Obj/Dae/StlMeshGeometry`` constructors raise
    ``TypeError``; this class does what they mean.
    """

    def __init__(self, data: Any, mesh_format: str) -> None:
        self.uuid = str(uuid.uuid4())
        self.data = data
        self.mesh_format = mesh_format

    def intrinsic_transform(self) -> np.ndarray:
        """Identity: scaling is carried by the node transform."""
        return np.eye(4)

    def lower_in_object(self, object_data: dict[str, Any]) -> str:
        """Add this geometry to a set_object payload and return its uuid."""
        lowered = {
            "uuid": self.uuid,
            "type": "_meshfile_geometry",
            "format": self.mesh_format,
            "data": self.data,
        }
        object_data.setdefault("geometries", []).append(lowered)
        return self.uuid


class _SetDaeObject:
    """A set_object command for a Collada file with its own materials (``_meshfile_object``)."""

    def __init__(self, path: str, dae_text: str, resources: dict[str, str]) -> None:
        self.path = path
        self.dae_text = dae_text
        self.resources = resources

    def lower(self) -> dict[str, Any]:
        """The command as meshcat's server and viewer expect it."""
        return {
            "type": "set_object",
            "path": self.path,
            "object": {
                "metadata": {"version": 4.5, "type": "Object"},
                "geometries": [],
                "materials": [],
                "object": {
                    "uuid": str(uuid.uuid4()),
                    "type": "_meshfile_object",
                    "format": "dae",
                    "data": self.dae_text,
                    "resources": self.resources,
                    "matrix": np.eye(4).ravel().tolist(),
                },
            },
        }


def _mesh_suffix(geom: pin.GeometryObject) -> str:
    path = geom.meshPath
    if path and Path(path).suffix.lower() in (".dae", ".stl", ".obj") and Path(path).is_file():
        return Path(path).suffix.lower()
    return ""


def _dae_resources(dae_path: Path, text: str) -> dict[str, str]:
    """Texture images referenced by a Collada file, as data URIs (the page fetches nothing)."""
    resources: dict[str, str] = {}
    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return resources
    for library in (e for e in root.iter() if e.tag.endswith("library_images")):
        for ref in (e for e in library.iter() if e.tag.endswith("init_from") and e.text):
            name = (ref.text or "").strip()
            target = Path(urllib.parse.unquote(name.removeprefix("file://")))
            if not target.is_absolute():
                target = dae_path.parent / target
            if target.is_file():
                mime = mimetypes.guess_type(target.name)[0] or "image/png"
                payload = base64.b64encode(target.read_bytes()).decode("ascii")
                resources[name] = f"data:{mime};base64,{payload}"
            else:
                warnings.warn(f"texture {name!r} of {dae_path} not found", stacklevel=4)
                resources[name] = _BLANK_PNG
    return resources


_COLLADA_PRIMITIVES = ("triangles", "polylist", "polygons", "trifans", "tristrips", "lines")


def _local_tag(element: ET.Element) -> str:
    return element.tag.rpartition("}")[2]


def _split_dae_primitives(text: str) -> str | None:
    """The Collada text with every multi-material geometry split into one geometry per material.

    meshcat 0.3.2's viewer drops a ``_meshfile_object`` geometry that has several primitive
    groups (``<triangles>`` with different materials): its ``merge_geometries`` nests the
    material array, and three.js then draws nothing for it (UR5's wrist bodies vanish, leaving
    only the blue caps). One geometry per group, each instanced where the original was, draws
    the same shape with its materials. Returns the text unchanged when nothing needs splitting,
    and None when the file is not XML (the caller then draws it in one colour).
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return None
    namespace = root.tag[1:].partition("}")[0] if root.tag.startswith("{") else ""
    parts: dict[str, list[str]] = {}
    for library in (e for e in root.iter() if _local_tag(e) == "library_geometries"):
        for index, geometry in enumerate(list(library)):
            mesh = next((c for c in geometry if _local_tag(c) == "mesh"), None)
            if mesh is None or not geometry.get("id"):
                continue
            prims = [c for c in mesh if _local_tag(c) in _COLLADA_PRIMITIVES]
            if len(prims) < 2:
                continue
            gid = geometry.get("id", "")
            library.remove(geometry)
            parts[gid] = []
            for k in range(len(prims)):
                clone = copy.deepcopy(geometry)
                clone_mesh = next(c for c in clone if _local_tag(c) == "mesh")
                for j, prim in enumerate(
                    [c for c in clone_mesh if _local_tag(c) in _COLLADA_PRIMITIVES]
                ):
                    if j != k:
                        clone_mesh.remove(prim)
                suffix = f"__part{k}"
                renamed = {}
                for element in clone.iter():
                    if element.get("id"):
                        renamed["#" + element.get("id", "")] = "#" + element.get("id", "") + suffix
                        element.set("id", element.get("id", "") + suffix)
                for element in clone.iter():
                    source = element.get("source")
                    if source in renamed:
                        element.set("source", renamed[source])
                library.insert(index + k, clone)
                parts[gid].append(gid + suffix)
    if not parts:
        return text
    for parent in list(root.iter()):
        for position, child in reversed(list(enumerate(parent))):
            url = child.get("url", "")
            if _local_tag(child) != "instance_geometry" or url[1:] not in parts:
                continue
            parent.remove(child)
            for offset, part in enumerate(parts[url[1:]]):
                instance = copy.deepcopy(child)
                instance.set("url", "#" + part)
                parent.insert(position + offset, instance)
    # Write the tags unprefixed with the namespace as a plain xmlns attribute: three.js's
    # ColladaLoader compares node names, so "ns0:node" would not be found.
    for element in root.iter():
        element.tag = _local_tag(element)
    if namespace:
        root.set("xmlns", namespace)
    return ET.tostring(root, encoding="unicode")


# ----------------------------------------------------------------------------- mesh simplification
@dataclass(frozen=True)
class _MeshPart:
    """Triangles of one colour of a mesh visual, in the geometry's frame (URDF scale applied)."""

    vertices: np.ndarray  # (v, 3) [m]
    faces: np.ndarray  # (f, 3) vertex indices
    color: int  # 0xRRGGBB
    opacity: float


class _IndexedMeshGeometry:
    """A ``BufferGeometry`` of positions and a triangle index, nothing else.

    Like meshcat's ``TriangularMeshGeometry`` but with a 16-bit index when the vertices allow it
    (half the size). No normals are sent: the parts are drawn flat-shaded.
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


def _cluster_vertices(
    vertices: np.ndarray, faces: np.ndarray, cell: float
) -> tuple[np.ndarray, np.ndarray]:
    """A mesh simplified by vertex clustering: vertices (v, 3) [m] and triangles (f, 3).

    The vertices in each cube of side ``cell`` [m] of a grid are merged into their mean;
    triangles that collapse (two corners in one cube) or repeat are dropped, and so are unused
    vertices. Detail smaller than a cell is lost; the shape is kept to about a cell.
    ``cell <= 0`` only drops degenerate and repeated triangles and unused vertices.
    """
    vertices = np.asarray(vertices, dtype=float)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if cell > 0 and len(vertices):
        keys = np.floor((vertices - vertices.min(axis=0)) / cell).astype(np.int64)
        _, cluster, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
        cluster = cluster.ravel()
        merged = np.zeros((len(counts), 3))
        np.add.at(merged, cluster, vertices)
        vertices = merged / counts[:, None]
        faces = cluster[faces]
    a, b, c = faces.T
    faces = faces[(a != b) & (b != c) & (a != c)]
    # The same triangle with the same orientation once (the reverse is a back face: kept).
    first = np.argmin(faces, axis=1)[:, None]
    faces = np.take_along_axis(faces, (first + np.arange(3)) % 3, axis=1)
    faces = np.unique(faces, axis=0)
    used, index = np.unique(faces, return_inverse=True)
    return vertices[used], index.reshape(-1, 3)


def _floats(element: ET.Element | None) -> np.ndarray:
    return np.array((element.text or "").split() if element is not None else [], dtype=float)


def _dae_transform(node: ET.Element) -> np.ndarray:
    """The 4x4 transform of a Collada ``<node>`` from its transform elements, in order."""
    T = np.eye(4)
    for child in node:
        tag, values = _local_tag(child), _floats(child)
        if tag == "matrix" and values.size == 16:
            T = T @ values.reshape(4, 4)
        elif tag == "translate" and values.size == 3:
            T = T @ _translation(values)
        elif tag == "scale" and values.size == 3:
            T = T @ np.diag(np.append(values, 1.0))
        elif tag == "rotate" and values.size == 4:
            axis, angle = values[:3], math.radians(values[3])
            if np.linalg.norm(axis) > 0:
                R = np.eye(4)
                R[:3, :3] = pin.AngleAxis(angle, axis / np.linalg.norm(axis)).matrix()
                T = T @ R
    return T


def _dae_effect_color(effect: ET.Element) -> tuple[int, float] | None:
    """Diffuse colour and opacity of a Collada effect; None if it is textured."""
    for shading in (e for e in effect.iter() if _local_tag(e) in ("phong", "blinn", "lambert",
                                                                     "constant")):
        for slot in ("diffuse", "emission"):
            channel = next((c for c in shading if _local_tag(c) == slot), None)
            if channel is None:
                continue
            if any(_local_tag(c) == "texture" for c in channel):
                return None
            rgba = _floats(next((c for c in channel if _local_tag(c) == "color"), None))
            if rgba.size >= 3:
                rgba = np.clip(rgba, 0.0, 1.0)
                return _color_int(rgba[:3], "color"), float(rgba[3]) if rgba.size > 3 else 1.0
    return 0xB3B3B3, 1.0


def _dae_mesh_parts(text: str) -> list[_MeshPart] | None:
    """The triangles of a Collada file grouped by colour, in the file's frame [m].

    Reads the visual scene (node transforms, ``<instance_node>``, the ``<unit>``), the
    geometries' positions and their ``<triangles>``/``<polylist>`` (polygons as fans) and each
    material's diffuse colour. Returns None for what it does not read (textures, other
    primitives, no scene): the caller then embeds the file as it is.
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return None
    ids = {e.get("id"): e for e in root.iter() if e.get("id")}

    def target(url: str | None) -> ET.Element | None:
        return ids.get((url or "")[1:]) if (url or "").startswith("#") else None

    unit = next((e for e in root.iter() if _local_tag(e) == "unit"), None)
    meter = float(unit.get("meter", "1")) if unit is not None else 1.0
    scene = next((e for e in root.iter() if _local_tag(e) == "instance_visual_scene"), None)
    visual = target(scene.get("url")) if scene is not None else None
    if visual is None:
        return None
    groups: dict[tuple[int, float], tuple[list[np.ndarray], list[np.ndarray]]] = {}
    count = 0

    def add_geometry(instance: ET.Element, T: np.ndarray) -> bool:
        nonlocal count
        geometry = target(instance.get("url"))
        mesh = next((c for c in geometry if _local_tag(c) == "mesh"), None) if geometry else None
        if mesh is None:
            return False
        bound = {
            m.get("symbol"): target(m.get("target"))
            for m in instance.iter() if _local_tag(m) == "instance_material"
        }
        for prim in mesh:
            tag = _local_tag(prim)
            if tag in ("source", "vertices", "extra", "lines", "linestrips"):
                continue  # no surface (line primitives are not drawn)
            if tag not in ("triangles", "polylist"):
                return False
            inputs = [c for c in prim if _local_tag(c) == "input"]
            vertex = next((i for i in inputs if i.get("semantic") == "VERTEX"), None)
            vertices = target(vertex.get("source")) if vertex is not None else None
            position = next(
                (i for i in vertices or () if i.get("semantic") == "POSITION"), None
            )
            source = target(position.get("source")) if position is not None else None
            if source is None:
                return False
            points = _floats(next((c for c in source if _local_tag(c) == "float_array"), None))
            points = points[: points.size // 3 * 3].reshape(-1, 3)
            stride = 1 + max(int(i.get("offset", "0")) for i in inputs)
            p_element = next((c for c in prim if _local_tag(c) == "p"), None)
            p = np.array((p_element.text or "").split() if p_element is not None else [],
                         dtype=np.int64)
            table = p[: p.size // stride * stride].reshape(-1, stride)
            offset = int(vertex.get("offset", "0")) if vertex is not None else 0
            corners = table[:, offset]
            if tag == "polylist":
                sizes = _floats(next((c for c in prim if _local_tag(c) == "vcount"), None))
                sizes = sizes.astype(np.int64)
                if sizes.sum() != len(corners) or np.any(sizes < 3):
                    return False
                starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
                fan = [np.column_stack([starts, starts + k, starts + k + 1])[sizes > k + 1]
                       for k in range(1, int(sizes.max()) - 1)]
                faces = corners[np.concatenate(fan)] if fan else np.zeros((0, 3), np.int64)
            else:
                faces = corners[: len(corners) // 3 * 3].reshape(-1, 3)
            if len(faces) == 0:
                continue
            if faces.max() >= len(points) or faces.min() < 0:
                return False
            material = bound.get(prim.get("material")) or ids.get(prim.get("material", ""))
            effect = None
            if material is not None:
                instance_effect = next(
                    (c for c in material if _local_tag(c) == "instance_effect"), None
                )
                effect = target(instance_effect.get("url")) if instance_effect is not None else None
            color = _dae_effect_color(effect) if effect is not None else (0xB3B3B3, 1.0)
            if color is None:
                return False
            world = points @ T[:3, :3].T + T[:3, 3]
            verts, tris = groups.setdefault(color, ([], []))
            tris.append(faces + sum(len(v) for v in verts))
            verts.append(world)
            count += len(faces)
        return True

    def walk(node: ET.Element, T: np.ndarray, depth: int) -> bool:
        if depth > 32:  # a cycle of instance_node references
            return False
        for child in node:
            tag = _local_tag(child)
            if tag == "node":
                if not walk(child, T @ _dae_transform(child), depth + 1):
                    return False
            elif tag == "instance_node":
                ref = target(child.get("url"))
                if ref is None or not walk(ref, T @ _dae_transform(ref), depth + 1):
                    return False
            elif tag == "instance_geometry" and not add_geometry(child, T):
                return False
        return True

    if not walk(visual, np.diag([meter, meter, meter, 1.0]), 0) or count == 0:
        return None
    return [
        _MeshPart(np.vstack(verts), np.vstack(tris), color, opacity)
        for (color, opacity), (verts, tris) in groups.items()
    ]


def _bvh_triangles(geom: pin.GeometryObject) -> tuple[np.ndarray, np.ndarray] | None:
    """The mesh Pinocchio loaded for a visual (URDF scale applied), or None."""
    shape = geom.geometry
    if not type(shape).__name__.startswith("BVHModel") or shape.num_tris == 0:
        return None
    vertices = np.asarray(shape.vertices(), dtype=float)
    tris = [shape.tri_indices(i) for i in range(shape.num_tris)]
    return vertices, np.array([[tri[0], tri[1], tri[2]] for tri in tris], dtype=np.int64)


def _mesh_parts(geom: pin.GeometryObject, cell: float) -> list[_MeshPart] | None:
    """A mesh visual as simplified triangles per colour, or None to embed the file as it is.

    A Collada file without a URDF material keeps its materials' colours (read by
    :func:`_dae_mesh_parts`, and used only if its shape matches the mesh Pinocchio loaded);
    every other mesh is drawn in the URDF colour from the triangles Pinocchio loaded. Each part
    is simplified by :func:`_cluster_vertices` with cubes of side ``cell`` [m].
    """
    bvh = _bvh_triangles(geom)
    if bvh is None:
        return None
    rgba = np.clip(np.asarray(geom.meshColor, dtype=float), 0, 1)
    parts = [_MeshPart(bvh[0], bvh[1], _color_int(rgba[:3], "meshColor"), float(rgba[3]))]
    if _mesh_suffix(geom) == ".dae" and not geom.overrideMaterial:
        text = Path(geom.meshPath).read_text(encoding="utf-8", errors="replace")
        read = _dae_mesh_parts(text)
        if read is None:
            return None  # textures or primitives not read here: the viewer's loader draws them
        scale = np.asarray(geom.meshScale, dtype=float)
        read = [_MeshPart(p.vertices * scale, p.faces, p.color, p.opacity) for p in read]
        lo = np.min([p.vertices.min(axis=0) for p in read], axis=0)
        hi = np.max([p.vertices.max(axis=0) for p in read], axis=0)
        size = float(np.linalg.norm(bvh[0].max(axis=0) - bvh[0].min(axis=0)))
        tol = 1e-3 * size + 1e-9
        if np.allclose(lo, bvh[0].min(axis=0), atol=tol) and np.allclose(
            hi, bvh[0].max(axis=0), atol=tol
        ):
            parts = read
        # else: a file this reader misplaces (an up axis Pinocchio applied, say): one colour.
    out = []
    for part in parts:
        vertices, faces = _cluster_vertices(part.vertices, part.faces, cell)
        if len(faces):
            out.append(_MeshPart(vertices, faces, part.color, part.opacity))
    return out or None


def _rotation_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def _visual_object(
    geom: pin.GeometryObject, mc: Any, cell: float = 0.0
) -> tuple[Any, np.ndarray] | None:
    """The meshcat object for one visual and its intrinsic transform (4, 4), or None if unsupported.

    A mesh file is drawn as a list of flat-shaded meshes, one per colour, simplified with cubes
    of side ``cell`` [m] (see :func:`_mesh_parts`). Returns ``(("dae", path, text), T)`` for a
    textured Collada file, drawn by the viewer's loader with its own materials.
    """
    mg = mc.geometry
    rgba = np.clip(np.asarray(geom.meshColor, dtype=float), 0, 1)
    opacity = float(rgba[3])
    material = mg.MeshPhongMaterial(
        color=_color_int(rgba[:3], "meshColor"), opacity=opacity, transparent=opacity < 1
    )
    suffix = _mesh_suffix(geom)
    parts = _mesh_parts(geom, cell) if suffix else None
    if parts:
        meshes = [
            mg.Mesh(
                _IndexedMeshGeometry(part.vertices, part.faces),
                mg.MeshPhongMaterial(color=part.color, opacity=part.opacity,
                                     transparent=part.opacity < 1, flatShading=True),
            )
            for part in parts
        ]
        return meshes, np.eye(4)
    if suffix:
        path = Path(geom.meshPath)
        scale = np.diag(np.append(np.asarray(geom.meshScale, dtype=float), 1.0))
        if suffix == ".dae":
            text = path.read_text(encoding="utf-8", errors="replace")
            if not geom.overrideMaterial:
                split = _split_dae_primitives(text)
                if split is not None:
                    return ("dae", path, split), scale
            return mg.Mesh(_MeshFileGeometry(text, "dae"), material), scale
        if suffix == ".obj":
            text = path.read_text(encoding="utf-8", errors="replace")
            return mg.Mesh(_MeshFileGeometry(text, "obj"), material), scale
        import umsgpack

        stl = umsgpack.Ext(0x12, path.read_bytes())  # a Uint8Array for three.js's STLLoader
        return mg.Mesh(_MeshFileGeometry(stl, "stl"), material), scale

    shape = geom.geometry
    kind = type(shape).__name__
    # three.js's cylinder has its axis along y, URDF's along z.
    y_to_z = _rotation_x(math.pi / 2)
    if kind == "Box":
        return mg.Mesh(mg.Box((2 * np.asarray(shape.halfSide)).tolist()), material), np.eye(4)
    if kind == "Sphere":
        return mg.Mesh(mg.Sphere(float(shape.radius)), material), np.eye(4)
    if kind == "Cylinder":
        cyl = mg.Cylinder(2 * float(shape.halfLength), float(shape.radius))
        return mg.Mesh(cyl, material), y_to_z
    if kind.startswith("BVHModel") and shape.num_tris > 0:  # a mesh format meshcat cannot read
        vertices = np.asarray(shape.vertices(), dtype=float)
        tris = [shape.tri_indices(i) for i in range(shape.num_tris)]
        faces = np.array([[tri[0], tri[1], tri[2]] for tri in tris])
        return mg.Mesh(mg.TriangularMeshGeometry(vertices, faces), material), np.eye(4)
    warnings.warn(
        f"visual {geom.name!r} ({kind}) cannot be drawn by meshcat; it is left out", stacklevel=4
    )
    return None


def _plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.eye(3)[int(np.argmin(np.abs(normal)))]
    e1 = np.cross(normal, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(normal, e1)


def _circle(center: np.ndarray, normal: np.ndarray, radius: float, n: int = 160) -> np.ndarray:
    """Points (n, 3) [m] on a circle, without repeating the first."""
    e1, e2 = _plane_basis(normal)
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return center + radius * (np.cos(a)[:, None] * e1 + np.sin(a)[:, None] * e2)


def _annulus(
    center: np.ndarray, normal: np.ndarray, r_inner: float, r_outer: float, n: int = 160
) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (v, 3) [m] and triangles (f, 3) of a flat band (a disc when r_inner = 0)."""
    outer = _circle(center, normal, r_outer, n)
    i = np.arange(n)
    j = (i + 1) % n
    if r_inner <= 0:
        vertices = np.vstack([center, outer])
        faces = np.column_stack([np.zeros(n, dtype=int), 1 + i, 1 + j])
    else:
        vertices = np.vstack([_circle(center, normal, r_inner, n), outer])
        faces = np.vstack([np.column_stack([i, n + i, j]), np.column_stack([j, n + i, n + j])])
    return vertices, faces


def _thin(points: np.ndarray, max_points: int) -> np.ndarray:
    """Every s-th point so that at most ``max_points`` remain, the last one included."""
    if len(points) <= max_points:
        return points
    step = math.ceil((len(points) - 1) / (max_points - 1))
    idx = np.arange(0, len(points), step)
    if idx[-1] != len(points) - 1:
        idx = np.append(idx, len(points) - 1)
    return points[idx]


def _dashes(points: np.ndarray, period: float, max_points: int) -> np.ndarray:
    """Segment ends (2 d, 3) [m] of a dashed line along a polyline (dash = gap = period / 2)."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    length = float(arc[-1])
    period = max(period, 2 * length / max_points)
    s = np.arange(0.0, length, period / 2)
    if len(s) % 2:
        s = np.append(s, length)
    keep = np.concatenate([[True], np.diff(arc) > 0])  # np.interp needs increasing abscissae
    return np.column_stack([np.interp(s, arc[keep], points[keep, k]) for k in range(3)])


def _resample(points: np.ndarray, spacing: float, max_points: int) -> np.ndarray:
    """Points (p, 3) [m] along a polyline about ``spacing`` apart (fewer if it is long)."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    length = float(arc[-1])
    if length < 0.5 * spacing:
        return points[:1]
    n = min(max_points, math.ceil(length / spacing)) + 1
    s = np.linspace(0.0, length, n)
    keep = np.concatenate([[True], seg > 0])
    return np.column_stack([np.interp(s, arc[keep], points[keep, k]) for k in range(3)])


def _tube(points: np.ndarray, radius: float, sides: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (v, 3) [m] and triangles (f, 3) of an open tube around a polyline (p >= 2)."""
    tangents = np.gradient(points, axis=0)
    tangents /= np.maximum(np.linalg.norm(tangents, axis=1, keepdims=True), 1e-12)
    normal = _plane_basis(tangents[0])[0]
    rings = []
    a = np.linspace(0.0, 2 * math.pi, sides, endpoint=False)
    for p, t in zip(points, tangents):
        # Parallel transport: the ring turns with the path, not about it.
        normal = normal - (normal @ t) * t
        length = float(np.linalg.norm(normal))
        normal = normal / length if length > 1e-9 else _plane_basis(t)[0]
        binormal = np.cross(t, normal)
        rings.append(p + radius * (np.cos(a)[:, None] * normal + np.sin(a)[:, None] * binormal))
    return np.vstack(rings), _ring_strip(len(points), sides)


def _ring_strip(rings: int, n: int) -> np.ndarray:
    """Triangles (f, 3) joining consecutive rings of ``n`` vertices each, stored ring by ring."""
    i = np.arange(rings - 1)[:, None] * n
    k = np.arange(n)[None, :]
    a0, a1 = (i + k).ravel(), (i + (k + 1) % n).ravel()
    b0, b1 = a0 + n, a1 + n
    return np.vstack([np.column_stack([a0, b0, a1]), np.column_stack([a1, b0, b1])])


def _ball(center: np.ndarray, radius: float, n: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (v, 3) [m] and triangles (f, 3) of a sphere (n meridians, n / 2 + 1 rings)."""
    lat = np.linspace(0.0, math.pi, n // 2 + 1)
    lon = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    ring = np.stack([np.outer(np.sin(lat), np.cos(lon)), np.outer(np.sin(lat), np.sin(lon)),
                     np.outer(np.cos(lat), np.ones(n))], axis=-1).reshape(-1, 3)
    return center + radius * ring, _ring_strip(len(lat), n)


def _merged(meshes: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """One mesh (vertices (v, 3), triangles (f, 3)) from several."""
    offsets = np.cumsum([0] + [len(v) for v, _ in meshes])
    return (np.vstack([v for v, _ in meshes]),
            np.vstack([f + o for (_, f), o in zip(meshes, offsets)]))


#: A trace's tube is resampled to points this many radii apart, at most this many per trace.
_TRACE_SPACING = 1.0
_TRACE_POINTS = 2000


def _draw_trace(node: Any, mg: Any, trace: RegionTrace) -> None:
    """A :class:`RegionTrace`: one translucent mesh for its stretches, one opaque for its marks."""
    r = trace.radius
    total = sum(float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) for p in trace.paths)
    spacing = max(_TRACE_SPACING * r, total / _TRACE_POINTS)
    pieces = []
    for path in trace.paths:
        pts = _resample(path, spacing, _TRACE_POINTS)
        pieces.append(_tube(pts, r) if len(pts) >= 2 else _ball(pts[0], r))
    color = _color_int(trace.color, "color")
    if pieces:
        fill = {"color": color, "opacity": trace.opacity, "transparent": True,
                "depthWrite": False}
        vertices, faces = _merged(pieces)
        node["band"].set_object(
            mg.Mesh(_IndexedMeshGeometry(vertices, faces), mg.MeshLambertMaterial(**fill))
        )
    if len(trace.marks):
        vertices, faces = _merged([_ball(m, 2 * r, 16) for m in trace.marks])
        node["marks"].set_object(
            mg.Mesh(_IndexedMeshGeometry(vertices, faces),
                    mg.MeshPhongMaterial(color=_shade(color, 0.8)))
        )


def _translation(v: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = v
    return T


def _draw_scene(
    vis: Any,
    mc: Any,
    model: pin.Model,
    geom_model: pin.GeometryModel,
    links: list[_LinkTrack],
    actual: np.ndarray | None,
    desired: np.ndarray | None,
    regions: list[RegionShape | RegionTrace],
    framing: _Framing,
    planar: bool,
) -> None:
    mg = mc.geometry
    center, camera = framing.center, framing.camera
    root = vis["elregion"]
    # The orbit controls look at the world origin: move the drawing so its centre is there.
    root.set_transform(_translation(-center))

    # Robot: one node per link, posed at the first frame and animated; visuals are children.
    link_name = _link_names(model)
    first_pose = {
        link.joint_id: pin.XYZQUATToSE3(
            np.concatenate([link.positions[0], link.quaternions[0]])
        ).homogeneous
        for link in links
    }
    dae_cache: dict[Path, dict[str, str]] = {}
    cell = _MESH_CELL * float(np.linalg.norm(framing.hi - framing.lo))
    for geom in geom_model.geometryObjects:
        made = _visual_object(geom, mc, cell)
        if made is None:
            continue
        obj, intrinsic = made
        node = root["robot"][link_name[geom.parentJoint]][_node_name(geom.name)]
        if isinstance(obj, list):
            for k, part in enumerate(obj):
                node[f"part_{k}"].set_object(part)
        elif isinstance(obj, tuple):
            _, dae_path, text = obj
            if dae_path not in dae_cache:
                dae_cache[dae_path] = _dae_resources(dae_path, text)
            vis.window.send(_SetDaeObject(node.path.lower(), text, dae_cache[dae_path]))
        else:
            node.set_object(obj)
        node.set_transform(geom.placement.homogeneous @ intrinsic)
    for link in links:
        root["robot"][link.name].set_transform(first_pose[link.joint_id])

    # Paths.
    scale = float(np.linalg.norm(camera))
    if actual is not None and len(actual) >= 2:
        pts = _thin(actual, MAX_PATH_POINTS).T.astype(np.float32)
        root["paths"]["actual"].set_object(
            mg.Line(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=ACTUAL_PATH_COLOR))
        )
    elif actual is not None:  # a run of one sample: mark where the tool was
        node = root["paths"]["actual"]
        node.set_object(mg.Sphere(scale / 300), mg.MeshBasicMaterial(color=ACTUAL_PATH_COLOR))
        node.set_transform(_translation(actual[0]))
    if desired is not None:
        dashes = _dashes(_thin(desired, 20 * MAX_PATH_POINTS), scale / 120, MAX_PATH_POINTS)
        node = root["paths"]["desired"]
        if len(dashes) >= 2:
            node.set_object(
                mg.LineSegments(
                    mg.PointsGeometry(dashes.T.astype(np.float32)),
                    mg.LineBasicMaterial(color=DESIRED_PATH_COLOR),
                )
            )
        else:  # a set point: mark it
            node.set_object(
                mg.Sphere(scale / 300), mg.MeshBasicMaterial(color=DESIRED_PATH_COLOR)
            )
            node.set_transform(_translation(desired[0]))

    # Regions.
    used: set[str] = set()
    for k, region in enumerate(regions):
        name = _node_name(region.label)
        if name in used:
            name = f"{name}_{k}"
        used.add(name)
        node = root["regions"][name]
        if isinstance(region, RegionTrace):
            _draw_trace(node, mg, region)
            continue
        c = np.array(region.center)
        color = _color_int(region.color, "color")
        line = mg.LineBasicMaterial(color=_shade(color, 0.7))
        fill = {"color": color, "opacity": region.opacity, "transparent": True, "depthWrite": False}
        radii = [r for r in (region.r_inner, region.r_outer) if r > 0]
        if region.normal is not None:
            n = np.array(region.normal)
            vertices, faces = _annulus(c, n, region.r_inner, region.r_outer)
            node["band"].set_object(
                mg.TriangularMeshGeometry(vertices, faces), mg.MeshBasicMaterial(**fill)
            )
            circles = [_circle(c, n, r) for r in radii]
        else:
            node["outer"].set_object(mg.Sphere(region.r_outer), mg.MeshPhongMaterial(**fill))
            node["outer"].set_transform(_translation(c))
            if region.r_inner > 0:
                inner = dict(fill, opacity=min(1.0, 1.5 * region.opacity))
                node["inner"].set_object(mg.Sphere(region.r_inner), mg.MeshPhongMaterial(**inner))
                node["inner"].set_transform(_translation(c))
            circles = [_circle(c, axis, r) for r in radii for axis in np.eye(3)]
        for i, pts in enumerate(circles):
            node[f"boundary_{i}"].set_object(
                mg.LineLoop(mg.PointsGeometry(pts.T.astype(np.float32)), line)
            )

    # A small frame at the robot base instead of the viewer's 0.5 m axes at the drawing centre.
    root["base_frame"].set_object(mg.triad(0.12 * scale * math.tan(math.radians(_FOV_DEG) / 2)))

    # Viewer furniture: light background, camera, a floor grid sized to the drawing for 3-D
    # robots (a planar robot is seen edge-on to the floor: no grid).
    vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    vis["/Background"].set_property("bottom_color", [0.84, 0.86, 0.9])
    vis["/Axes"].set_property("visible", False)
    vis["/Grid"].set_property("visible", False)
    if not planar:
        grid = _floor_grid(framing.lo, framing.hi).T.astype(np.float32)
        root["floor_grid"].set_object(
            mg.LineSegments(mg.PointsGeometry(grid), mg.LineBasicMaterial(color=0xB4B8BF))
        )
    cam = vis["/Cameras/default/rotated/<object>"]
    cam.set_property("fov", _FOV_DEG)
    # The camera sits in a frame rotated by +90 deg about x: world (x, y, z) is (x, z, -y) there.
    cam.set_property("position", [float(camera[0]), float(camera[2]), float(-camera[1])])


def _set_animation(
    vis: Any, mc: Any, links: list[_LinkTrack], keys: np.ndarray, fps: float
) -> None:
    """One clip per link node with a position and a quaternion track; loops on open."""
    anim_mod = mc.animation
    animation = anim_mod.Animation(default_framerate=fps)
    times = keys.tolist()
    for link in links:
        tracks = {
            "position": anim_mod.AnimationTrack(
                "position", "vector3", times, link.positions.tolist()
            ),
            "quaternion": anim_mod.AnimationTrack(
                "quaternion", "quaternion", times, link.quaternions.tolist()
            ),
        }
        path = vis["elregion"]["robot"][link.name].path
        animation.clips[path] = anim_mod.AnimationClip(tracks=tracks, fps=fps)
    if links:
        vis.set_animation(animation, play=True, repetitions=math.inf)


# ----------------------------------------------------------------------------- page and file
def _css_color(color: int) -> str:
    return f"#{color:06x}"


def _finish_page(
    page: str,
    title: str,
    has_actual: bool,
    has_desired: bool,
    regions: list[RegionShape | RegionTrace],
) -> str:
    """Set the page title and add a legend overlay (plain HTML, nothing fetched)."""
    esc = html.escape(title)
    page = page.replace("<title>MeshCat</title>", f"<title>{esc}</title>", 1)
    rows = []

    def row(swatch: str, text: str) -> None:
        rows.append(f'<div><span style="{swatch}"></span> {html.escape(text)}</div>')

    line = "display:inline-block;width:22px;height:0;vertical-align:middle;border-top:2px "
    if has_actual:
        row(line + f"solid {_css_color(ACTUAL_PATH_COLOR)}", "tool path")
    if has_desired:
        row(line + f"dashed {_css_color(DESIRED_PATH_COLOR)}", "desired path")
    for region in regions:
        color = _color_int(region.color, "color")
        box = (
            "display:inline-block;width:20px;height:10px;vertical-align:middle;"
            f"background:{_css_color(color)};opacity:{max(region.opacity, 0.35):.2f};"
            f"border:1px solid {_css_color(_shade(color, 0.7))}"
        )
        row(box, region.label)
    legend = (
        '<div id="elregion-legend" style="position:absolute;left:8px;top:8px;z-index:10;'
        "font:12px/1.5 sans-serif;color:#222;background:rgba(255,255,255,0.75);"
        f'padding:6px 9px;border-radius:4px;pointer-events:none"><b>{esc}</b>{"".join(rows)}</div>'
    )
    end = page.rfind("</body>")  # the last one: the viewer's script may contain the string
    return page[:end] + legend + page[end:] if end >= 0 else page + legend


def _write_atomic(out: Path, data: bytes) -> None:
    """Write ``data`` to ``out`` through a temporary file in the same folder and a rename."""
    try:
        fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp")
    except OSError as e:
        raise InvalidOutputPath(f"cannot write in {out.parent}: {e.strerror}") from e
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, out)
    except BaseException as e:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(e, OSError):
            raise InvalidOutputPath(f"cannot write {out}: {e.strerror or e}") from e
        raise
