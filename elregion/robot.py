"""The robot layer: the one place in elregion that calls Pinocchio.

A :class:`Robot` is a fixed-base serial chain loaded from a URDF file (or from an
example-robot-data name), reduced to the joints that move a chosen task frame, with a task space
(frame position, or full pose with the angular rows scaled by a characteristic length). At a state
``(q, dq)`` it gives the inertia matrix M, the Coriolis matrix C, the gravity torque G, the task
Jacobian J, its time derivative J̇, forward kinematics and the kinematic Hessian ∂J/∂q.

Everything else in elregion is a function of what this module returns.
"""

from __future__ import annotations

import contextlib
import copy
import os
import tempfile
import threading
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from elregion.exceptions import (
    FloatingBaseError,
    FrameNotFound,
    InvalidParameter,
    MalformedURDF,
    NoActuatedJoints,
    UnknownRobot,
    URDFNotFound,
)
from elregion.resources import bundled_robots

__all__ = ["Robot", "TaskSpace", "Terms", "known_robot_names"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_TWIST_AXES = ("x", "y", "z", "rx", "ry", "rz")
_ACTUATED_TYPES = ("revolute", "continuous", "prismatic")
# Frames whose name says "end of the chain", in order of preference for the default task frame.
_TOOL_HINTS = ("tool", "tcp", "ee", "end_effector", "flange", "hand", "gripper")


@dataclass(frozen=True)
class TaskSpace:
    """The task coordinates controlled at the task frame.

    Attributes:
        kind: ``"position"`` (frame origin) or ``"pose"`` (origin and orientation).
        axes: Names of the task coordinates, e.g. ``("x", "z")`` for a robot moving in the x-z
            plane, or ``("x", "y", "z", "rx", "ry", "rz")`` for a full pose.
        selection: Rows that map the frame's twist ``[v; L ω]`` (world-aligned, shape (6,)) to the
            task velocity, shape (m, 6). Its rows are orthonormal.
        length: Characteristic length L [m] that scales the angular rows of a pose task, so that
            every task coordinate is in metres.
    """

    kind: str
    axes: tuple[str, ...]
    selection: np.ndarray
    length: float

    @property
    def dim(self) -> int:
        """Number of task coordinates m."""
        return len(self.axes)

    @property
    def position_rows(self) -> np.ndarray:
        """Boolean mask (m,) of the task rows that are translations."""
        return np.abs(self.selection[:, :3]).sum(axis=1) > 0.5

    @property
    def position_axes(self) -> np.ndarray:
        """Unit rows of the translation task axes in the world, shape (mp, 3): x_pos = S p."""
        return self.selection[self.position_rows, :3]


class Terms(NamedTuple):
    """Kinematic and dynamic terms of a robot at one state; absent items are ``None``.

    Attributes:
        q: Joint positions [rad or m], shape (n,).
        dq: Joint velocities [rad/s or m/s], shape (n,).
        p: Task frame position in the world [m], shape (3,).
        R: Task frame orientation in the world, shape (3, 3).
        x: Task coordinates [m], shape (m,) (see :meth:`Robot.task_coordinates`).
        J: Task Jacobian, shape (m, n).
        dJ: Time derivative of the task Jacobian, shape (m, n).
        M: Joint-space inertia matrix, shape (n, n), symmetric.
        C: Coriolis matrix with Ṁ = C + Cᵀ, shape (n, n).
        G: Gravity torque [N·m or N], shape (n,).
    """

    q: np.ndarray
    dq: np.ndarray
    p: np.ndarray
    R: np.ndarray
    x: np.ndarray
    J: np.ndarray
    dJ: np.ndarray | None
    M: np.ndarray | None
    C: np.ndarray | None
    G: np.ndarray | None


def known_robot_names() -> list[str]:
    """Names accepted by :meth:`Robot.from_name`: bundled robots, then example-robot-data's."""
    from example_robot_data.robots_loader import ROBOTS

    return sorted(bundled_robots()) + sorted(ROBOTS)


def _package_dirs(urdf_path: Path) -> list[str]:
    """Folders in which ``package://NAME/...`` mesh paths are looked up."""
    dirs = [str(p) for p in urdf_path.resolve().parents]
    dirs += [d for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    try:
        from example_robot_data import getModelPath

        erd = Path(
            getModelPath("ur_description/urdf/ur5_robot.urdf")
        )  # .../example-robot-data/robots
        dirs.append(str(erd.resolve().parents[1]))
    except Exception:  # example-robot-data is optional for user URDFs  # noqa: BLE001
        pass
    return dirs


def _read_urdf(path: Path) -> tuple[str, ET.Element]:
    """Read and check a URDF file; return its text (continuous joints made revolute) and root."""
    if not path.exists():
        raise URDFNotFound(f"URDF file not found: {path}")
    if not path.is_file():
        raise URDFNotFound(f"URDF path is not a file: {path}")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise URDFNotFound(f"cannot read URDF file {path}: {e}") from e
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        raise MalformedURDF(f"malformed XML in URDF file {path}: {e}") from e
    if root.tag != "robot":
        raise MalformedURDF(
            f"{path} is XML but not a URDF: root element is <{root.tag}>, not <robot>"
        )

    joints = root.findall("joint")
    for joint in joints:
        kind = joint.get("type", "")
        if kind in ("floating", "planar"):
            raise FloatingBaseError(
                f"URDF {path} has a {kind} joint {joint.get('name')!r}: elregion supports "
                "fixed-base serial robots only (revolute, continuous, prismatic and fixed joints)"
            )
    actuated = [j for j in joints if j.get("type") in _ACTUATED_TYPES and j.find("mimic") is None]
    if not actuated:
        raise NoActuatedJoints(
            f"URDF {path} has no actuated joint (revolute, continuous or prismatic); "
            f"it has {len(joints)} joint(s)"
        )

    _check_structure(path, root)
    _validate_with_yourdfpy(path, text)

    changed = _rename_joints_named_like_links(root)

    # Pinocchio represents a continuous joint by (cos, sin) with nq = 2 != nv; the controllers work
    # on angles, so a continuous joint becomes a revolute joint with a one-turn range.
    for joint in actuated:
        if joint.get("type") == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ET.SubElement(joint, "limit")
            limit.set("lower", repr(-np.pi))
            limit.set("upper", repr(np.pi))
            changed = True
    if changed:
        text = ET.tostring(root, encoding="unicode")
    return text, root


def _build_model(path: Path, text: str) -> pin.Model:
    """Pinocchio's model of checked URDF text; urdfdom's complaints go into the error."""
    with _captured_stderr() as parser_messages:
        try:
            return pin.buildModelFromXML(text)
        except (RuntimeError, ValueError) as e:
            error = e
    said = " ".join(line for line in parser_messages()[:4] if not line.startswith("at line"))
    raise MalformedURDF(f"Pinocchio cannot build a model from {path}: {error}"
                        + (f" (urdfdom: {said})" if said else "")) from error


_STDERR_LOCK = threading.Lock()


@contextlib.contextmanager
def _captured_stderr():
    """Catch what C++ code (urdfdom) prints on file descriptor 2; yields a reader of its lines.

    The command line promises one line on stderr for bad input: the parser's own lines go into
    the error message instead.
    """
    lines: list[str] = []
    # File descriptor 2 belongs to the whole process: redirect it from the main thread only,
    # one capture at a time (other threads, e.g. Dask workers, parse with urdfdom's lines shown).
    if threading.current_thread() is not threading.main_thread() or not _STDERR_LOCK.acquire(
            blocking=False):
        yield lambda: lines
        return
    try:
        try:
            saved = os.dup(2)
        except OSError:  # no usable stderr: nothing to catch
            yield lambda: lines
            return
        try:
            sink = tempfile.TemporaryFile(mode="w+b")
            os.dup2(sink.fileno(), 2)
        except OSError:  # no temporary file: do without the capture
            os.close(saved)
            yield lambda: lines
            return
        try:
            yield lambda: lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            text = sink.read().decode("utf-8", "replace")
            sink.close()
            lines.extend(ln.strip() for ln in text.splitlines() if ln.strip())
    finally:
        _STDERR_LOCK.release()


def _numbers(path: Path, elem: ET.Element | None, attr: str, count: int,
             default: tuple[float, ...], what: str) -> np.ndarray:
    """``count`` finite numbers from ``elem.get(attr)`` (``default`` if absent)."""
    raw = None if elem is None else elem.get(attr)
    if raw is None:
        return np.asarray(default, dtype=float)
    try:
        values = np.array([float(v) for v in raw.split()])
    except ValueError:
        values = np.zeros(0)
    if values.shape != (count,) or not np.all(np.isfinite(values)):
        raise MalformedURDF(f"invalid URDF {path}: {what} {attr}={raw!r}: expected {count} "
                            "finite number(s)")
    return values


def _check_structure(path: Path, root: ET.Element) -> None:
    """Refuse, with the element named, what would make a wrong model or an unclear error later.

    Names present and unique; every joint between two existing links, one parent per link and
    one root (a tree); a finite non-zero axis and lower ≤ upper on each moving joint; finite
    origins; masses ≥ 0 and positive semi-definite inertias.
    """
    if not root.get("name"):
        raise MalformedURDF(f"invalid URDF {path}: <robot> has no name attribute")
    links = root.findall("link")
    names = [link.get("name") for link in links]
    for kind, items in (("link", names), ("joint", [j.get("name") for j in root.findall("joint")])):
        if any(not n for n in items):
            raise MalformedURDF(f"invalid URDF {path}: a <{kind}> has no name attribute")
        dup = sorted({str(n) for n in items if items.count(n) > 1})
        if dup:
            raise MalformedURDF(f"invalid URDF {path}: duplicate {kind} name(s) {dup}")
    children: dict[str | None, str | None] = {}
    for joint in root.findall("joint"):
        jname = joint.get("name")
        ends: dict[str, str | None] = {}
        for end in ("parent", "child"):
            element = joint.find(end)
            ends[end] = None if element is None else element.get("link")
            if ends[end] not in names:
                raise MalformedURDF(f"invalid URDF {path}: joint {jname!r} has {end} link "
                                    f"{ends[end]!r}, which is not a <link> of the file")
        if ends["child"] in children:
            raise MalformedURDF(f"invalid URDF {path}: link {ends['child']!r} is the child of two "
                                f"joints ({children[ends['child']]!r}, {jname!r}): not a tree")
        children[ends["child"]] = jname
        _numbers(path, joint.find("origin"), "xyz", 3, (0, 0, 0), f"joint {jname!r} origin")
        _numbers(path, joint.find("origin"), "rpy", 3, (0, 0, 0), f"joint {jname!r} origin")
        if joint.get("type") not in _ACTUATED_TYPES:
            continue
        axis = _numbers(path, joint.find("axis"), "xyz", 3, (1, 0, 0), f"joint {jname!r} axis")
        if np.linalg.norm(axis) < 1e-9:
            raise MalformedURDF(f"invalid URDF {path}: joint {jname!r} has a zero axis")
        limit = joint.find("limit")
        for attr in ("effort", "velocity"):
            value = _numbers(path, limit, attr, 1, (0.0,), f"joint {jname!r} limit")
            if value[0] < 0:
                raise MalformedURDF(f"invalid URDF {path}: joint {jname!r} has {attr} "
                                    f"{value[0]:g} < 0")
        if joint.get("type") != "continuous" and limit is not None:
            lo = _numbers(path, limit, "lower", 1, (0.0,), f"joint {jname!r} limit")[0]
            hi = _numbers(path, limit, "upper", 1, (0.0,), f"joint {jname!r} limit")[0]
            if lo > hi:
                raise MalformedURDF(f"invalid URDF {path}: joint {jname!r} has limits lower = "
                                    f"{lo:g} > upper = {hi:g}")
    roots = [n for n in names if n not in children]
    if len(roots) != 1:
        raise MalformedURDF(f"invalid URDF {path}: {len(roots)} root links {roots[:5]}; a serial "
                            "robot has exactly one (the base)")
    for link in links:
        inertial = link.find("inertial")
        if inertial is None:
            continue
        what = f"link {link.get('name')!r} inertial"
        mass = _numbers(path, inertial.find("mass"), "value", 1, (0.0,), what + " mass")[0]
        if mass < 0:
            raise MalformedURDF(f"invalid URDF {path}: {what} has mass {mass:g} < 0 [kg]")
        inertia_tag = inertial.find("inertia")
        i = {a: _numbers(path, inertia_tag, a, 1, (0.0,), what)[0]
             for a in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        inertia = np.array([[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]],
                            [i["ixz"], i["iyz"], i["izz"]]])
        lowest = float(np.linalg.eigvalsh(inertia)[0])
        # Exported URDFs carry rounding (TIAGo's antenna: −3.5e−8 kg·m²): refuse only what
        # matters, a negative moment or a clearly indefinite inertia.
        if lowest < -max(1e-2 * float(np.trace(inertia)), 1e-6) or np.any(np.diag(inertia) < 0):
            raise MalformedURDF(f"invalid URDF {path}: {what} has an inertia that is not positive "
                                f"semi-definite (smallest eigenvalue {lowest:.3g} [kg·m²])")
        _numbers(path, inertial.find("origin"), "xyz", 3, (0, 0, 0), what + " origin")


def _rename_joints_named_like_links(root: ET.Element) -> bool:
    """Rename a joint called like a link to ``<name>_joint``; True if any was renamed.

    Some URDFs (SO-100's ``gripper``) name a link and a joint alike. Pinocchio makes a frame of
    each and then cannot look either up by name ("Several frames match the filter"), e.g. when
    it locks that joint. The link keeps its name, since task frames are named by links.
    """
    links = {link.get("name") for link in root.findall("link")}
    joints = {joint.get("name") for joint in root.findall("joint")}
    renamed = {}
    for joint in root.findall("joint"):
        name = joint.get("name")
        if name in links:
            new = f"{name}_joint"
            while new in links or new in joints:
                new += "_"
            joint.set("name", new)
            joints.add(new)
            renamed[name] = new
    for mimic in root.iter("mimic"):
        if mimic.get("joint") in renamed:
            mimic.set("joint", renamed[mimic.get("joint")])
    return bool(renamed)


def _validate_with_yourdfpy(path: Path, text: str) -> None:
    import io

    import yourdfpy

    try:
        urdf = yourdfpy.URDF.load(
            io.BytesIO(text.encode("utf-8")),
            build_scene_graph=False,
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
            filename_handler=lambda fname: fname,
        )
    except Exception as e:  # yourdfpy raises many kinds of error on bad input  # noqa: BLE001
        raise MalformedURDF(f"invalid URDF {path}: {type(e).__name__}: {e}") from e
    if not urdf.validate(validation_fn=lambda errors: not errors):
        first = "; ".join(str(err) for err in urdf.errors[:3])
        raise MalformedURDF(f"invalid URDF {path}: {first}")


def _axis_rows(selection: np.ndarray) -> np.ndarray | None:
    """Indices of the twist rows a selection picks, if every row is a unit axis; else None."""
    rows = []
    for row in selection:
        k = int(np.argmax(np.abs(row)))
        if not (np.isclose(row[k], 1.0) and np.allclose(np.delete(row, k), 0.0)):
            return None
        rows.append(k)
    return np.array(rows, dtype=np.intp)


def _frame_depth(model: pin.Model, frame_id: int) -> int:
    return len(model.supports[model.frames[frame_id].parentJoint])


def _default_frame(model: pin.Model) -> str:
    """The tool frame at the end of the deepest chain (preferring names such as tool0, tcp)."""
    candidates = [
        i
        for i, f in enumerate(model.frames)
        if f.type in (pin.FrameType.BODY, pin.FrameType.FIXED_JOINT, pin.FrameType.OP_FRAME)
        and f.parentJoint > 0
    ]
    if not candidates:
        raise NoActuatedJoints("the model has no frame moved by a joint")
    hinted = [i for i in candidates if any(h in model.frames[i].name.lower() for h in _TOOL_HINTS)]
    for pool in (hinted, candidates):
        body = [i for i in pool if model.frames[i].type != pin.FrameType.FIXED_JOINT]
        pool = body or pool
        if not pool:
            continue
        deepest = max(_frame_depth(model, i) for i in pool)
        # Among the deepest, the last one declared is the furthest down the chain.
        return model.frames[[i for i in pool if _frame_depth(model, i) == deepest][-1]].name
    raise NoActuatedJoints("the model has no frame moved by a joint")  # pragma: no cover


def _finite_range(lo: float, hi: float, revolute: bool) -> tuple[float, float]:
    """A finite sampling range inside [lo, hi] (one turn for revolute, ±1 m for prismatic)."""
    span = np.pi if revolute else 1.0
    lo2 = max(lo, -span) if np.isfinite(lo) else -span
    hi2 = min(hi, span) if np.isfinite(hi) else span
    if lo2 >= hi2:  # the limits lie outside [-span, span]: use them as they are
        lo2, hi2 = lo, hi
    return float(lo2), float(hi2)


class Robot:
    """A fixed-base serial robot with a task frame, backed by a Pinocchio model.

    Build one with :meth:`from_urdf` or :meth:`from_name`. Joints that do not move the task frame
    (a gripper's fingers, say) and the joints named in ``lock`` are locked at the reference
    configuration, so ``n`` below is the number of joints that remain.

    Attributes:
        name: Robot name (URDF ``<robot name>`` or the example-robot-data name).
        urdf_path: Path of the URDF file.
        frame: Name of the task frame.
        task: The task space.
        joint_names: Names of the n joints, in Pinocchio's order.
        lower, upper: Joint position limits, shape (n,) [rad or m].
        effort: Joint effort limits [N·m or N], shape (n,); ``inf`` where the URDF gives none.
        velocity_limit: Joint velocity limits, shape (n,) [rad/s or m/s].
        q_home: Reference configuration, shape (n,): the SRDF's ``default`` posture for
            example-robot-data robots, else zero (moved inside the limits).
        mass_scale: Factor applied to every link's mass and inertia (1 for the true model).
        revolute: Boolean mask (n,) of revolute joints.
    """

    def __init__(
        self,
        *,
        full_model: pin.Model,
        urdf_text: str,
        urdf_path: Path,
        name: str,
        frame: str | None = None,
        task: str | None = None,
        lock: tuple[str, ...] | list[str] = (),
        q_reference: np.ndarray | None = None,
        length: float | None = None,
        package_dirs: list[str] | None = None,
    ) -> None:
        self.name = name
        self.urdf_path = urdf_path
        self._urdf_text = urdf_text
        self._package_dirs = package_dirs or []
        self._full_model = full_model
        self.mass_scale = 1.0

        frames = [f.name for f in full_model.frames]
        frame = frame or _default_frame(full_model)
        if not full_model.existFrame(frame):
            raise FrameNotFound(frame, frames)
        frame_parent = full_model.frames[full_model.getFrameId(frame)].parentJoint

        joint_names = list(full_model.names)[1:]
        unknown = [j for j in lock if j not in joint_names]
        if unknown:
            raise InvalidParameter("lock", unknown, f"joint names among {joint_names}")
        support = set(full_model.supports[frame_parent])
        lock_ids = [
            jid
            for jid in range(1, full_model.njoints)
            if jid not in support or full_model.names[jid] in lock
        ]
        q_ref = np.asarray(
            q_reference if q_reference is not None else pin.neutral(full_model), dtype=float
        )
        q_ref = np.clip(q_ref, full_model.lowerPositionLimit, full_model.upperPositionLimit)
        self._lock_ids = lock_ids
        self._q_reference_full = q_ref
        model = (
            pin.buildReducedModel(full_model, lock_ids, q_ref)
            if lock_ids
            else pin.Model(full_model)
        )
        if model.nv == 0:
            raise NoActuatedJoints(f"no actuated joint moves frame {frame!r}")
        if model.nq != model.nv:
            raise InvalidParameter(
                "URDF joints",
                [model.names[j] for j in range(1, model.njoints)],
                "1-DoF revolute or prismatic joints only (ball/spherical joints are unsupported)",
            )
        self.model = model
        self.data = model.createData()
        self.frame = frame
        self.frame_id = model.getFrameId(frame)
        self.joint_names = list(model.names)[1:]
        self.n = model.nv
        self.lower = model.lowerPositionLimit.copy()
        self.upper = model.upperPositionLimit.copy()
        effort = model.effortLimit.copy()
        self.effort = np.where(effort > 0, effort, np.inf)
        self.velocity_limit = model.velocityLimit.copy()
        self.revolute = np.array(
            [model.joints[j].shortname().startswith("JointModelR") for j in range(1, model.njoints)]
        )
        kept = [full_model.getJointId(nm) for nm in self.joint_names]
        q_home = np.array([q_ref[full_model.joints[j].idx_q] for j in kept])
        if q_reference is None:
            # Zero if it is within the limits, else the middle of the range.
            mid = 0.5 * (self.lower + self.upper)
            inside = (self.lower <= 0) & (0 <= self.upper)
            q_home = np.where(inside, 0.0, np.where(np.isfinite(mid), mid, 0.0))
        self.q_home = q_home
        self.sample_lower, self.sample_upper = (
            np.array(v)
            for v in zip(
                *(
                    _finite_range(lo, hi, r)
                    for lo, hi, r in zip(self.lower, self.upper, self.revolute)
                )
            )
        )
        self.task = self._make_task(task, length)
        self._scaled_selection = self.task.selection @ np.diag(
            [1.0, 1.0, 1.0, self.task.length, self.task.length, self.task.length]
        )
        self._position_selection = self.task.selection[:, :3]
        self._fast_rows = _axis_rows(self.task.selection)
        self._row_scale = np.where(np.arange(6) >= 3, self.task.length, 1.0)[
            self._fast_rows if self._fast_rows is not None else slice(0, 0)
        ][:, None]
        self._tril = np.tril_indices(self.n, -1)
        self._visual_model: pin.GeometryModel | None = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike[str],
        *,
        frame: str | None = None,
        task: str | None = None,
        lock: tuple[str, ...] | list[str] = (),
        length: float | None = None,
        q_reference: np.ndarray | None = None,
    ) -> Robot:
        """Load a fixed-base robot from a URDF file.

        Args:
            path: URDF file. ``package://`` mesh paths are looked up in the file's parent folders,
                ``ROS_PACKAGE_PATH`` and example-robot-data.
            frame: Task frame name; default: the tool frame at the end of the deepest chain.
            task: ``"position"`` or ``"pose"``; default: pose for robots with 6 or more joints
                moving the frame, position otherwise.
            lock: Further joint names to lock at the reference configuration.
            length: Characteristic length L [m] for the angular rows of a pose task; default:
                half the largest distance of the frame from the base over random configurations.
            q_reference: Full-model configuration at which locked joints are held, shape (nq,).

        Raises:
            URDFNotFound, MalformedURDF, FloatingBaseError, NoActuatedJoints, FrameNotFound,
            InvalidParameter.
        """
        path = Path(path)
        text, root = _read_urdf(path)
        full = _build_model(path, text)
        return cls(
            full_model=full,
            urdf_text=text,
            urdf_path=path,
            name=root.get("name") or path.stem,
            frame=frame,
            task=task,
            lock=lock,
            q_reference=q_reference,
            length=length,
            package_dirs=_package_dirs(path),
        )

    @classmethod
    def from_name(
        cls,
        name: str,
        *,
        frame: str | None = None,
        task: str | None = None,
        lock: tuple[str, ...] | list[str] = (),
        length: float | None = None,
    ) -> Robot:
        """Load a bundled robot (``exo2dof``) or a fixed-base robot of example-robot-data.

        The example-robot-data robots are held, for locked joints and as ``q_home``, at their SRDF
        ``default`` posture when they have one.

        Raises:
            UnknownRobot: The name is not known (the message lists the known names).
            FloatingBaseError: The robot is a floating-base robot (legged, humanoid, ...).
        """
        bundled = bundled_robots()
        if name in bundled:
            robot = cls.from_urdf(bundled[name], frame=frame, task=task, lock=lock, length=length)
            robot.name = name
            return robot
        from example_robot_data import getModelPath
        from example_robot_data.robots_loader import ROBOTS

        if name not in ROBOTS:
            raise UnknownRobot(name, known_robot_names())
        loader = ROBOTS[name]
        if loader.free_flyer:
            raise FloatingBaseError(
                f"example-robot-data robot {name!r} has a floating base; elregion supports "
                "fixed-base robots (e.g. ur5, panda, kinova, z1)"
            )
        if not loader.urdf_filename:
            raise UnknownRobot(name, known_robot_names())
        rel = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
        model_dir = getModelPath(rel)
        path = Path(model_dir) / rel
        q_ref = None
        if loader.srdf_filename:
            srdf = Path(model_dir) / loader.path / loader.srdf_subpath / loader.srdf_filename
            text, _ = _read_urdf(path)
            full = _build_model(path, text)
            try:
                pin.loadReferenceConfigurations(full, str(srdf), False)
                refs = full.referenceConfigurations
                key = loader.ref_posture or "default"
                if key in refs:
                    q_ref = np.array(refs[key])
                elif "half_sitting" in refs:  # pragma: no cover - humanoids are floating anyway
                    q_ref = np.array(refs["half_sitting"])
            except RuntimeError:  # an SRDF without reference postures
                q_ref = None
        robot = cls.from_urdf(
            path, frame=frame, task=task, lock=lock, length=length, q_reference=q_ref
        )
        robot.name = name
        if q_ref is not None:
            robot.q_home = np.clip(robot.q_home, robot.lower, robot.upper)
        return robot

    def with_mass_scale(self, scale: float) -> Robot:
        """A copy whose link masses and inertias are multiplied by ``scale`` (a model error).

        The kinematics are unchanged. Used to give a controller a wrong model of the plant.
        """
        if not np.isfinite(scale) or scale <= 0:
            raise InvalidParameter("mass scale", scale, "a finite number > 0")
        other = copy.copy(self)
        other.model = pin.Model(self.model)
        for i in range(1, other.model.njoints):
            inertia = other.model.inertias[i]
            other.model.inertias[i] = pin.Inertia(
                inertia.mass * scale, inertia.lever.copy(), inertia.inertia * scale
            )
        other.data = other.model.createData()
        other.mass_scale = self.mass_scale * scale
        return other

    def _make_task(self, task: str | None, length: float | None) -> TaskSpace:
        if task is None:
            task = "pose" if self.n >= 6 else "position"
        if task not in ("position", "pose"):
            raise InvalidParameter("task", task, "'position' or 'pose'")
        rng = np.random.default_rng(12345)
        samples = rng.uniform(self.sample_lower, self.sample_upper, size=(32, self.n))
        jacobians, reach = [], 0.0
        base = np.zeros(3)
        for q in samples:
            pin.computeJointJacobians(self.model, self.data, q)
            pin.updateFramePlacement(self.model, self.data, self.frame_id)
            jacobians.append(self._frame_jacobian())
            reach = max(
                reach, float(np.linalg.norm(self.data.oMf[self.frame_id].translation - base))
            )
        if length is None:
            length = max(0.5 * reach, 0.1)
        elif not np.isfinite(length) or length <= 0:
            raise InvalidParameter("length", length, "a characteristic length > 0 [m]")
        rows = 3 if task == "position" else 6
        scale = np.diag([1.0, 1.0, 1.0, length, length, length])[:rows, :6]
        stacked = np.hstack([scale @ J for J in jacobians])  # (rows, 32 n)
        u, s, _ = np.linalg.svd(stacked, full_matrices=True)
        tol = 1e-9 * max(s[0], 1e-12)
        rank = int(np.sum(s > tol))
        if rank == 0:
            raise NoActuatedJoints(f"no joint moves frame {self.frame!r}")
        null = u[:, rank:]  # task directions the frame never moves along
        axis_null = [int(np.argmax(np.abs(c))) for c in null.T]
        if all(np.isclose(np.abs(c[k]), 1.0, atol=1e-8) for c, k in zip(null.T, axis_null)):
            keep = [k for k in range(rows) if k not in axis_null]
            selection = np.eye(6)[keep]
            axes = tuple(_TWIST_AXES[k] for k in keep)
        else:
            basis = u[:, :rank].T  # orthonormal rows spanning the motion
            selection = np.zeros((rank, 6))
            selection[:, :rows] = basis
            axes = tuple(f"u{k + 1}" for k in range(rank))
        return TaskSpace(kind=task, axes=axes, selection=selection, length=float(length))

    # ------------------------------------------------------------------ queries
    def __repr__(self) -> str:
        return (
            f"Robot({self.name!r}, n={self.n}, joints={self.joint_names}, frame={self.frame!r}, "
            f"task={self.task.kind}({', '.join(self.task.axes)}))"
        )

    def require_task_rank(self) -> None:
        """Check that the task can be tracked at all: m ≤ n.

        J (m × n) with m > n has rank < m everywhere, so the frame cannot follow the task and
        every configuration is singular. The model itself is fine; a controller is not.

        Raises:
            InvalidParameter: The task has more directions than the robot has joints.
        """
        if self.task.dim > self.n:
            raise InvalidParameter(
                "task",
                f"{self.task.kind} ({', '.join(self.task.axes)})",
                f"at most {self.n} task direction(s), one per joint moving frame {self.frame!r} "
                f"({', '.join(self.joint_names)}); a task-space controller needs n >= m"
                + (" — use a position task" if self.task.kind == "pose" else "")
                + " — lock fewer joints or use a robot with more joints",
            )

    @property
    def frames(self) -> list[str]:
        """Names of all frames of the (reduced) model."""
        return [f.name for f in self.model.frames]

    def check_configuration(self, q: np.ndarray, name: str = "q") -> np.ndarray:
        """Return ``q`` as a float array of shape (n,), checked.

        Raises:
            InvalidParameter: ``q`` has the wrong length, is not finite or is outside the limits.
        """
        try:
            arr = np.asarray(q, dtype=float).reshape(-1)
        except (TypeError, ValueError) as e:
            raise InvalidParameter(name, q, f"{self.n} numbers") from e
        if arr.shape != (self.n,):
            raise InvalidParameter(
                name, arr.tolist(), f"{self.n} values, one per joint {self.joint_names}"
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidParameter(name, arr.tolist(), "finite values")
        bad = (arr < self.lower - 1e-9) | (arr > self.upper + 1e-9)
        if np.any(bad):
            k = int(np.argmax(bad))
            raise InvalidParameter(
                name,
                arr.tolist(),
                f"values within the joint limits; {self.joint_names[k]} = {arr[k]:.4g} is outside "
                f"[{self.lower[k]:.4g}, {self.upper[k]:.4g}]",
            )
        return arr

    # ------------------------------------------------------------------ kinematics and dynamics
    def update(
        self, q: np.ndarray, dq: np.ndarray, *, dynamics: bool = True, jacobian_dot: bool = True
    ) -> Terms:
        """All terms at ``(q, dq)`` in one pass over the model.

        Args:
            q: Joint positions, shape (n,).
            dq: Joint velocities, shape (n,).
            dynamics: Also compute M, C and G.
            jacobian_dot: Also compute J̇.
        """
        model, data, fid = self.model, self.data, self.frame_id
        if jacobian_dot:
            pin.computeJointJacobiansTimeVariation(model, data, q, dq)
        else:
            pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacement(model, data, fid)
        placement = data.oMf[fid]
        p, R = placement.translation.copy(), placement.rotation.copy()  # views into data
        J = self._select(self._frame_jacobian())
        dJ = self._select(self._frame_jacobian(time_variation=True)) if jacobian_dot else None
        M = C = G = None
        if dynamics:
            M = pin.crba(model, data, q)  # upper triangle only: mirror it
            M[self._tril] = M.T[self._tril]
            C = pin.computeCoriolisMatrix(model, data, q, dq)
            G = pin.computeGeneralizedGravity(model, data, q).copy()
        return Terms(q, dq, p, R, self._coordinates(p, R), J, dJ, M, C, G)

    def _frame_jacobian(self, time_variation: bool = False) -> np.ndarray:
        """The world-aligned (6, n) frame Jacobian (or J̇) of the last kinematics pass.

        Pinocchio's binding returns a one-joint model's (6, 1) Jacobian as a (6,) vector.
        """
        get = pin.getFrameJacobianTimeVariation if time_variation else pin.getFrameJacobian
        J6 = get(self.model, self.data, self.frame_id, _LWA)
        return J6 if J6.ndim == 2 else J6.reshape(6, self.n)

    def _select(self, J6: np.ndarray) -> np.ndarray:
        """Task rows of a (6, n) world-aligned frame Jacobian, angular rows scaled by L."""
        if self._fast_rows is None:
            return self._scaled_selection @ J6
        return J6[self._fast_rows] * self._row_scale

    def _coordinates(self, p: np.ndarray, R: np.ndarray) -> np.ndarray:
        if self.task.kind == "position":
            if self._fast_rows is not None:
                return p[self._fast_rows]
            return self._position_selection @ p
        return self._scaled_selection @ np.concatenate([p, pin.log3(R)])

    def base_point(self) -> np.ndarray:
        """World position [m] of the first joint: the origin a reach is measured from."""
        pin.forwardKinematics(self.model, self.data, self.q_home)
        return self.data.oMi[1].translation.copy()

    def frame_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Task frame position [m] (3,) and rotation (3, 3) in the world at ``q``."""
        pin.framesForwardKinematics(self.model, self.data, q)
        placement = self.data.oMf[self.frame_id]
        return placement.translation.copy(), placement.rotation.copy()

    def task_coordinates(self, q: np.ndarray) -> np.ndarray:
        """Task coordinates x(q) [m], shape (m,).

        For a position task, the frame position along the task axes. For a pose task, the
        position followed by L times the rotation vector log(R) (for logging and plots; errors
        between orientations are taken with :meth:`task_error`, not by subtraction).
        """
        return self._coordinates(*self.frame_pose(q))

    def task_error(
        self, p: np.ndarray, R: np.ndarray, p_d: np.ndarray, R_d: np.ndarray
    ) -> np.ndarray:
        """Task error Δx = x − x_d [m], shape (m,).

        The position part is p − p_d; the orientation part is L·log(R R_dᵀ), whose rate is
        L(ω − ω_d), so that the task Jacobian maps joint velocities to the error rate.
        """
        if self.task.kind == "position":
            if self._fast_rows is not None:
                return p[self._fast_rows] - p_d[self._fast_rows]
            return self._position_selection @ (p - p_d)
        return self._scaled_selection @ np.concatenate([p - p_d, pin.log3(R @ R_d.T)])

    @staticmethod
    def orientation_error(R: np.ndarray, R_d: np.ndarray) -> float:
        """Angle [rad] of the rotation from R_d to R: ‖log(R R_dᵀ)‖, in [0, π]."""
        return float(np.linalg.norm(pin.log3(R @ R_d.T)))

    def position_error(self, p: np.ndarray, p_d: np.ndarray) -> np.ndarray:
        """Position part of the task error [m] along the task's translation axes."""
        return (self._position_selection @ (p - p_d))[self.task.position_rows]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Task Jacobian J(q), shape (m, n)."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacement(self.model, self.data, self.frame_id)
        return self._scaled_selection @ self._frame_jacobian()

    def kinematic_hessian(self, q: np.ndarray) -> np.ndarray:
        """∂J/∂q at ``q``: array H of shape (m, n, n) with ``H[:, j, k] = ∂J[:, j]/∂q_k``.

        Pinocchio's Python binding returns the (6, n, n) tensor with a column-major buffer
        (DESIGN.md §3); it is reordered here and checked against finite differences in the tests.
        """
        return self.jacobian_and_hessian(q)[1]

    def jacobian_and_hessian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Task Jacobian (m, n) and kinematic Hessian (m, n, n) at ``q`` in one pass."""
        model, data, fid = self.model, self.data, self.frame_id
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacement(model, data, fid)
        J6 = self._frame_jacobian()
        pin.computeJointKinematicHessians(model, data)
        raw = pin.getFrameKinematicHessian(model, data, fid, _LWA)
        H6 = raw.ravel("C").reshape((6, self.n, self.n), order="F")
        return self._scaled_selection @ J6, np.einsum("ri,ijk->rjk", self._scaled_selection, H6)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia matrix M(q), shape (n, n)."""
        M = pin.crba(self.model, self.data, q)
        M[self._tril] = M.T[self._tril]
        return M

    def coriolis(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Coriolis matrix C(q, dq), shape (n, n), with Ṁ − 2C skew-symmetric."""
        return pin.computeCoriolisMatrix(self.model, self.data, q, dq).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity torque G(q), shape (n,)."""
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def inverse_dynamics(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """τ = M ddq + C dq + G (recursive Newton–Euler)."""
        return pin.rnea(self.model, self.data, q, dq, ddq).copy()

    def forward_dynamics(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations of the free robot under ``tau`` (articulated-body algorithm)."""
        return pin.aba(self.model, self.data, q, dq, tau).copy()

    # ------------------------------------------------------------------ geometry (viz)
    def visual_model(self) -> pin.GeometryModel:
        """Visual geometry of the reduced model (meshes resolved through ``package://`` dirs).

        Raises:
            MalformedURDF: A mesh file cannot be found or read.
        """
        if self._visual_model is None:
            try:
                geom = pin.buildGeomFromUrdfString(
                    self._full_model,
                    self._urdf_text,
                    pin.GeometryType.VISUAL,
                    package_dirs=self._package_dirs,
                )
            except (RuntimeError, ValueError) as e:  # a mesh file that is not there
                raise MalformedURDF(
                    f"cannot load the visual geometry of {self.urdf_path}: {e} (looked in "
                    f"{', '.join(self._package_dirs) or 'no package folders'})"
                ) from e
            if self._lock_ids:
                _, geoms = pin.buildReducedModel(
                    self._full_model, [geom], self._lock_ids, self._q_reference_full
                )
                geom = geoms[0]
            self._visual_model = geom
        return self._visual_model
