"""Reading and checking URDF files: the robot layer's door to the file system.

:func:`read_urdf` reads a file within the size limits below, decodes it as its XML declaration or
byte-order mark says, parses it and checks its structure, so that what is wrong is named here
and not by a C++ parser later. It rewrites what Pinocchio would model differently from what
elregion needs (continuous joints, joints named like links, mimic joints Pinocchio cannot
couple). :func:`build_model` makes the Pinocchio model, urdfdom's complaints caught into the
error message; :func:`build_visual_model` loads the meshes, refusing special files first.

The default checks need neither yourdfpy nor trimesh (most of a load's time when imported);
``validate="full"`` adds yourdfpy's validation (the ``[urdf]`` extra installs it).

Limits, checked before Pinocchio sees the file (module constants; assign to raise them):
    MAX_URDF_BYTES: Largest file read, 32 MiB (example-robot-data's largest URDF is 0.2 MB).
    MAX_LINKS: Most ``<link>`` elements, 1000. urdfdom walks the tree recursively: a chain of
        a few thousand links overflows its stack and kills the process.
    MAX_JOINTS: Most moving joints on one chain from the base, 64 (humanoids have ~40 joints
        in all, arms 6–7 on a chain). Pinocchio's data grow as n³ (a 1000-joint chain needs
        tens of GB) and the singularity analysis much faster than n.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import stat
import tempfile
import threading
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from elregion.exceptions import InvalidParameter, MalformedURDF, URDFNotFound, URDFTooLarge
from elregion.robot.urdf_checks import (  # the limits live with the checks that apply them
    MAX_JOINTS,
    MAX_LINKS,
    MOVING_TYPES,
    _check_kinds,
    _check_size,
    check_structure,
)

__all__ = ["MAX_JOINTS", "MAX_LINKS", "MAX_URDF_BYTES", "MOVING_TYPES", "VALIDATIONS",
           "URDFDocument", "build_document_model", "build_model", "build_visual_model",
           "check_structure", "package_dirs", "read_urdf", "validate_with_yourdfpy"]

MAX_URDF_BYTES = 32 * 2**20
VALIDATIONS = ("basic", "full")
# A URDF nests six deep (robot/link/visual/geometry/mesh); deeper is not a robot, and
# ElementTree's serialisation recurses once per level.
_MAX_DEPTH = 64


@dataclass(frozen=True)
class URDFDocument:
    """A checked URDF, rewritten for Pinocchio.

    Attributes:
        path: The file it was read from.
        name: The ``<robot name>``.
        text: XML for Pinocchio: no comments, no declaration; continuous joints made revolute
            with a one-turn range, joints named like a link renamed ``<name>_joint``.
        mimics: Mimic joints Pinocchio is asked to couple, mapped to the joint they follow.
        uncoupled_mimics: Mimic joints modelled as independent joints, mapped to the reason
            (e.g. the joint they name does not exist). They may be held, not controlled.
    """

    path: Path
    name: str
    text: str
    mimics: dict[str, str] = field(default_factory=dict)
    uncoupled_mimics: dict[str, str] = field(default_factory=dict)


def read_urdf(path: str | os.PathLike[str], *, validate: str = "basic") -> URDFDocument:
    """Read, decode, parse and check a URDF file.

    Args:
        path: The URDF file.
        validate: ``"basic"``: elregion's structural checks (Pinocchio's urdfdom parser checks
            the rest when the model is built); ``"full"``: also yourdfpy's validation (slower:
            it imports trimesh).

    Raises:
        InvalidParameter: ``path`` is not a path (e.g. URDF text), or ``validate`` is unknown.
        URDFNotFound: The file does not exist, is not a regular file or cannot be read.
        URDFTooLarge: The file exceeds MAX_URDF_BYTES, MAX_LINKS or MAX_JOINTS.
        MalformedURDF: Not XML, not a URDF, or an element is invalid (the message names it).
        FloatingBaseError, NoActuatedJoints: Not a fixed-base robot with a moving joint.
    """
    if validate not in VALIDATIONS:
        raise InvalidParameter("validate", validate, "'basic' (elregion's and urdfdom's "
                               "checks) or 'full' (also yourdfpy's)")
    path = _as_path(path)
    root = _parse(path, _read_bytes(path))
    _check_size(path, root)
    _check_kinds(path, root)
    check_structure(path, root)
    if validate == "full":
        validate_with_yourdfpy(path, ET.tostring(root, encoding="unicode"))
    _rename_joints_named_like_links(root)
    mimics, uncoupled = _sort_mimics(root)
    _make_continuous_revolute(root)
    return URDFDocument(path=path, name=str(root.get("name")),
                        text=ET.tostring(root, encoding="unicode"), mimics=mimics,
                        uncoupled_mimics=uncoupled)


def _as_path(path: object) -> Path:
    """``path`` as a Path; URDF text or a non-path is refused with what to pass instead."""
    text = os.fspath(path) if isinstance(path, (str, os.PathLike)) else None
    if not isinstance(text, str):
        raise InvalidParameter("URDF path", path, "the path of a URDF file (str or os.PathLike)")
    if text.lstrip().startswith("<"):
        shown = " ".join(text.split())
        raise InvalidParameter("URDF path", shown[:40] + ("..." if len(shown) > 40 else ""),
                               "the path of a URDF file, not URDF text: pass a path (write the "
                               "text to a .urdf file first)")
    if "\0" in text:
        raise InvalidParameter("URDF path", text, "a path without NUL characters")
    return Path(text)


def _read_bytes(path: Path) -> bytes:
    """The bytes of a regular file of at most MAX_URDF_BYTES."""
    try:
        info = path.stat()
    except (FileNotFoundError, NotADirectoryError):
        raise URDFNotFound(f"URDF file not found: {path}") from None
    except OSError as e:
        if e.errno == errno.ENAMETOOLONG:
            longest = max((len(p) for p in path.parts), default=0)
            raise URDFNotFound(f"URDF path is too long for the file system ({len(str(path))} "
                               f"characters, the longest name {longest}; names are limited to "
                               f"255 bytes, paths to 4096): {path}") from None
        raise URDFNotFound(f"cannot read URDF file {path}: {e.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        raise URDFNotFound(f"URDF path is not a file but a {_file_kind(info.st_mode)}: {path}")
    if info.st_size > MAX_URDF_BYTES:
        raise URDFTooLarge(f"URDF file {path} has {info.st_size} bytes, more than "
                           f"MAX_URDF_BYTES = {MAX_URDF_BYTES} "
                           "(elregion.robot.urdf.MAX_URDF_BYTES)")
    try:
        with path.open("rb") as f:
            data = f.read(MAX_URDF_BYTES + 1)  # the file may have grown since the stat
    except OSError as e:
        raise URDFNotFound(f"cannot read URDF file {path}: {e.strerror}") from None
    if len(data) > MAX_URDF_BYTES:
        raise URDFTooLarge(f"URDF file {path} has more than MAX_URDF_BYTES = {MAX_URDF_BYTES} "
                           "bytes (elregion.robot.urdf.MAX_URDF_BYTES)")
    return data


def _file_kind(mode: int) -> str:
    kinds = ((stat.S_ISDIR, "folder"), (stat.S_ISCHR, "character device"),
             (stat.S_ISBLK, "block device"), (stat.S_ISFIFO, "FIFO (named pipe)"),
             (stat.S_ISSOCK, "socket"))
    return next((name for test, name in kinds if test(mode)), "special file")


def _parse(path: Path, data: bytes) -> ET.Element:
    """The root ``<robot>`` of the XML bytes, decoded as their declaration or BOM says."""
    try:
        root = ET.fromstring(data)  # expat reads the declared encoding, UTF-16 by its BOM
    except ET.ParseError as e:
        raise MalformedURDF(f"malformed XML in URDF file {path}: {e}{_encoding_hint(data)}") from e
    except LookupError as e:  # encoding="..." that Python does not know
        raise MalformedURDF(f"malformed XML in URDF file {path}: {e}; declare UTF-8, UTF-16 or "
                            "ISO-8859-1, or save the file as UTF-8") from e
    if root.tag != "robot":
        raise MalformedURDF(
            f"{path} is XML but not a URDF: root element is <{root.tag}>, not <robot>"
        )
    stack = [(root, 1)]
    while stack:
        element, depth = stack.pop()
        if depth > _MAX_DEPTH:
            raise MalformedURDF(f"invalid URDF {path}: <{element.tag}> is nested {depth} "
                                f"elements deep; a URDF needs fewer than {_MAX_DEPTH}")
        stack.extend((child, depth + 1) for child in element)
    return root


def _encoding_hint(data: bytes) -> str:
    """Why undeclared non-UTF-8 bytes do not parse, if that is the reason."""
    if data.startswith((b"\xef\xbb\xbf", b"\xff\xfe", b"\xfe\xff")) or re.match(
            rb"\s*<\?xml[^>]*encoding", data):
        return ""
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as e:
        return (f" (byte 0x{data[e.start]:02x} at offset {e.start} is not UTF-8 and the file "
                "declares no encoding: add <?xml version=\"1.0\" encoding=\"ISO-8859-1\"?> or "
                "the encoding it is in, or save it as UTF-8)")
    return ""

def _rename_joints_named_like_links(root: ET.Element) -> None:
    """Rename a joint called like a link to ``<name>_joint``.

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


def _sort_mimics(root: ET.Element) -> tuple[dict[str, str], dict[str, str]]:
    """Mimic joints Pinocchio can couple (→ followed joint), and the others (→ why not).

    Pinocchio couples a mimic joint to an existing independent moving joint only; the others'
    ``<mimic>`` is removed, so that the model is still built (the joint then moves on its own,
    which is right for a held joint and is refused for a controlled one).
    """
    moving = {str(j.get("name")): j for j in root.findall("joint")
              if j.get("type") in MOVING_TYPES}
    mimics: dict[str, str] = {}
    uncoupled: dict[str, str] = {}
    for name, joint in moving.items():
        mimic = joint.find("mimic")
        if mimic is None:
            continue
        target = str(mimic.get("joint"))
        if target == name or target not in moving:
            uncoupled[name] = f"mimics {target!r}, which is not another moving joint of the file"
        elif moving[target].find("mimic") is not None:
            uncoupled[name] = (f"mimics {target!r}, itself a mimic joint (Pinocchio couples a "
                               "joint to an independent one only)")
        else:
            mimics[name] = target
            continue
        joint.remove(mimic)
    return mimics, uncoupled


def _make_continuous_revolute(root: ET.Element) -> None:
    """Make continuous joints revolute with a one-turn range.

    Pinocchio represents a continuous joint by (cos, sin), nq = 2 != nv; the controllers work
    on angles. The limit keeps the file's effort and velocity; urdfdom requires both once a
    ``<limit>`` is there, so an absent one is written as 0, which the robot reads as "none".
    """
    for joint in root.findall("joint"):
        if joint.get("type") != "continuous":
            continue
        joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = ET.SubElement(joint, "limit")
        limit.set("lower", repr(-np.pi))
        limit.set("upper", repr(np.pi))
        for attr in ("effort", "velocity"):
            limit.set(attr, limit.get(attr, "0"))


def validate_with_yourdfpy(where: Path, text: str) -> None:
    """Validate with yourdfpy (``validate="full"``); imports yourdfpy and trimesh (~1 s).

    Raises:
        MalformedURDF: yourdfpy cannot read the text or finds it invalid.
        ImportError: yourdfpy is not installed (the ``[urdf]`` extra).
    """
    import io

    try:
        import yourdfpy
    except ImportError as e:
        raise ImportError(f"validate='full' needs yourdfpy: pip install 'elregion[urdf]' ({e})") \
            from e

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
        raise MalformedURDF(f"invalid URDF {where} (yourdfpy): {type(e).__name__}: {e}") from e
    if not urdf.validate(validation_fn=lambda errors: not errors):
        first = "; ".join(str(err) for err in urdf.errors[:3])
        raise MalformedURDF(f"invalid URDF {where} (yourdfpy): {first}")


def build_model(text: str, where: object, *, mimic: bool = False) -> pin.Model:
    """Pinocchio's model of checked URDF text; urdfdom's complaints go into the error.

    Args:
        text: URDF XML.
        where: The file the text is from, for messages.
        mimic: Couple mimic joints to the joint they follow (else they are independent).

    Raises:
        MalformedURDF: Pinocchio cannot build the model.
    """
    with _captured_stderr() as parser_messages:
        try:
            return pin.buildModelFromXML(text, mimic=True) if mimic else pin.buildModelFromXML(text)
        except (RuntimeError, ValueError) as e:
            error = e
        except TypeError as e:  # no mimic argument: Pinocchio before 3.4
            raise MalformedURDF(f"Pinocchio {pin.__version__} cannot couple mimic joints (3.4 "
                                "and later can)") from e
    said = " ".join(line for line in parser_messages()[:4] if not line.startswith("at line"))
    raise MalformedURDF(f"Pinocchio cannot build a model from {where}: {_one_line(error)}"
                        + (f" (urdfdom: {said})" if said else "")) from error


def build_document_model(doc: URDFDocument) -> tuple[pin.Model, dict[str, str]]:
    """The model of a document, mimic joints coupled where Pinocchio can.

    Returns:
        The model and the uncoupled mimic joints, mapped to why. Pinocchio couples a mimic joint
        only if the joint it follows comes first in its tree order; if it cannot, every mimic
        joint is left uncoupled.
    """
    if not doc.mimics:
        return build_model(doc.text, doc.path), dict(doc.uncoupled_mimics)
    try:
        return build_model(doc.text, doc.path, mimic=True), dict(doc.uncoupled_mimics)
    except MalformedURDF as e:
        cause = e.__cause__
        reason = _one_line(cause) if isinstance(cause, (RuntimeError, ValueError)) else str(e)
        model = build_model(doc.text, doc.path)
    return model, {**doc.uncoupled_mimics, **{
        j: f"mimics {t!r}, which Pinocchio cannot couple it to ({reason})"
        for j, t in doc.mimics.items()}}


def _one_line(error: Exception) -> str:
    """A C++ exception's message on one line (its "message:" part if it has one)."""
    text = str(error)
    found = re.search(r"message:\s*(.*)", text, flags=re.DOTALL)
    return " ".join((found.group(1) if found else text).split())


_STDERR_LOCK = threading.Lock()


@contextlib.contextmanager
def _captured_stderr():
    """Catch what C++ code (urdfdom, assimp) prints on file descriptor 2; yields a line reader.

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


def package_dirs(urdf_path: Path) -> list[str]:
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


def _resolve_resource(filename: str, dirs: list[str]) -> str | None:
    """Where Pinocchio will look for a mesh (its retrieveResourcePath); None if nowhere.

    Raises:
        ValueError: A URL scheme Pinocchio does not handle.
    """
    scheme, sep, rest = filename.partition("://")
    if sep and scheme in ("package", "model"):
        return next((f"{d}/{rest}" for d in dirs if os.path.exists(f"{d}/{rest}")), None)
    if sep and scheme == "file":
        return rest
    if sep:
        raise ValueError(f"scheme {scheme!r}:// is not handled (use package://, model://, "
                         "file:// or a path)")
    if not os.path.isabs(filename):
        return next((f"{d}/{filename}" for d in dirs if os.path.exists(f"{d}/{filename}")),
                    None)
    return filename


def build_visual_model(model: pin.Model, text: str, where: object,
                       dirs: list[str]) -> pin.GeometryModel:
    """Visual geometry of ``model`` from its URDF text, meshes looked up in ``dirs``.

    Every mesh is checked to be a regular file first: assimp would block on a FIFO, read
    /dev/zero or a folder and print its complaints on stderr.

    Raises:
        MalformedURDF: A mesh file is missing, not a regular file, or cannot be loaded.
    """
    prefix = f"cannot load the visual geometry of {where}"
    looked = f"(looked in {', '.join(dirs) or 'no package folders'})"
    for link in ET.fromstring(text).findall("link"):
        for mesh in link.findall("visual/geometry/mesh"):
            filename = str(mesh.get("filename"))
            what = f"link {link.get('name')!r} mesh {filename!r}"
            try:
                found = _resolve_resource(filename, dirs)
                info = None if found is None else os.stat(found)
            except ValueError as e:
                raise MalformedURDF(f"{prefix}: {what}: {e}") from None
            except OSError as e:
                raise MalformedURDF(f"{prefix}: {what} ({found}): {e.strerror} {looked}") from None
            if info is None:
                raise MalformedURDF(f"{prefix}: {what} is not found {looked}")
            if not stat.S_ISREG(info.st_mode):
                raise MalformedURDF(f"{prefix}: {what} ({found}) is a "
                                    f"{_file_kind(info.st_mode)}, not a mesh file")
    with _captured_stderr() as loader_messages:
        try:
            return pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL,
                                               package_dirs=dirs)
        except (RuntimeError, ValueError) as e:
            error = e
    said = " ".join(loader_messages()[:3])
    raise MalformedURDF(f"{prefix}: {_one_line(error)}" + (f" (loader: {said})" if said else "")
                        + f" {looked}") from error
