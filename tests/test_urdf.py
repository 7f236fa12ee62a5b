"""Reading and checking URDF files: bad and hostile input, encodings, limits, mimic joints.

Unit-first: small URDF texts written to temporary files, loaded with ``Robot.from_urdf`` or
:func:`elregion.robot.urdf.read_urdf`; the command line's one-line contract in a few child
processes.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import elregion
from elregion import Robot
from elregion.exceptions import FrameDoesNotMove, MasslessLink, MimicJointError, URDFTooLarge
from elregion.robot import urdf
from tests.conftest import EXO_URDF, planar_urdf

ROOT = EXO_URDF.parents[2]
_INERTIA = '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
_LIMIT = f'<limit lower="{-np.pi}" upper="{np.pi}" effort="50" velocity="5"/>'
_CYLINDER = '<cylinder radius="0.02" length="0.3"/>'


def run_cli(*args: str) -> subprocess.CompletedProcess:
    """The command line in a fresh interpreter, as a user runs it."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "elregion", *args], capture_output=True,
                          text=True, cwd=ROOT, env=env, timeout=300)


def assert_one_line_exit_2(proc: subprocess.CompletedProcess, *fragments: str) -> None:
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr and "internal error" not in proc.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


def mimic_arm(target: str = "j2", multiplier: float = 0.5, offset: float = 0.1) -> str:
    """A planar 3R arm whose third joint mimics ``target``: q3 = multiplier·q_target + offset."""
    text = planar_urdf([0.3, 0.2, 0.1])
    marker = '<child link="l3"/>'
    assert marker in text
    return text.replace(marker, marker + f'<mimic joint="{target}" multiplier="{multiplier}" '
                        f'offset="{offset}"/>', 1)


def with_tip_on_l2(text: str) -> str:
    """``text`` with a frame ``l2_tip`` at the end of link l2 (0.2 m out): moved by j1 and j2."""
    return text.replace("</robot>", '<joint name="l2_tip_joint" type="fixed"><parent link="l2"/>'
                        '<child link="l2_tip"/><origin xyz="0.2 0 0"/></joint>'
                        '<link name="l2_tip"/></robot>')


# ----------------------------------------------------------------------------- bad URDFs
def test_missing_urdf(tmp_path) -> None:
    with pytest.raises(elregion.URDFNotFound, match="not found") as info:
        Robot.from_urdf(tmp_path / "nope.urdf")
    assert isinstance(info.value, FileNotFoundError)


def test_urdf_path_is_a_folder(tmp_path) -> None:
    with pytest.raises(elregion.URDFNotFound, match="not a file"):
        Robot.from_urdf(tmp_path)


def test_malformed_xml(write_urdf) -> None:
    path = write_urdf("<robot name='x'><link name='a'></robot>")
    with pytest.raises(elregion.MalformedURDF, match="malformed XML"):
        Robot.from_urdf(path)


def test_xml_that_is_not_urdf(write_urdf) -> None:
    with pytest.raises(elregion.MalformedURDF, match="not a URDF"):
        Robot.from_urdf(write_urdf("<sdf version='1.6'/>"))


def test_invalid_urdf_structure(write_urdf) -> None:
    text = planar_urdf([0.3, 0.2]).replace('<parent link="l1"/>', '<parent link="missing_link"/>')
    with pytest.raises(elregion.MalformedURDF):
        Robot.from_urdf(write_urdf(text))


def test_floating_joint_is_refused(write_urdf) -> None:
    text = planar_urdf([0.3, 0.2]).replace('name="j1" type="revolute"', 'name="j1" type="floating"')
    with pytest.raises(elregion.FloatingBaseError, match="floating joint 'j1'"):
        Robot.from_urdf(write_urdf(text))


def test_no_actuated_joints(write_urdf) -> None:
    text = planar_urdf([0.3, 0.2]).replace('type="revolute"', 'type="fixed"')
    with pytest.raises(elregion.NoActuatedJoints, match="no actuated joint"):
        Robot.from_urdf(write_urdf(text))


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('<mass value="1', '<mass value="nan', "finite number"),
        ('<mass value="1', '<mass value="-1', "mass -1 < 0"),
        ('name="j2" type="revolute"', 'name="j1" type="revolute"', "duplicate joint"),
        ('<child link="l2"/>', '<child link="nowhere"/>', "not a <link>"),
        ('<robot name="planar">', "<robot>", "no name"),
        ('ixx="', 'ixx="-', "not positive semi-definite"),
    ],
)
def test_structural_errors_name_the_element(write_urdf, old, new, message) -> None:
    text = planar_urdf([0.3, 0.2])
    assert old in text
    with pytest.raises(elregion.MalformedURDF, match=message):
        Robot.from_urdf(write_urdf(text.replace(old, new, 1)))


def test_zero_axis_and_inverted_limits_are_refused(write_urdf) -> None:
    with pytest.raises(elregion.MalformedURDF, match="zero axis"):
        Robot.from_urdf(write_urdf(planar_urdf([0.3, 0.2], axis="0 0 0")))
    text = planar_urdf([0.3, 0.2]).replace(f'lower="{-np.pi}" upper="{np.pi}"',
                                           f'lower="{np.pi}" upper="{-np.pi}"', 1)
    with pytest.raises(elregion.MalformedURDF, match="lower = .* > upper"):
        Robot.from_urdf(write_urdf(text))


def test_parser_messages_go_into_the_error_not_stderr(tmp_path, capfd) -> None:
    # urdfdom prints its complaints on file descriptor 2 (a limit without effort, as in
    # example-robot-data's bravo7); they belong in the one-line error.
    text = planar_urdf([0.3, 0.2]).replace(' effort="50"', "", 1)
    with pytest.raises(elregion.MalformedURDF, match="urdfdom: .*effort"):
        urdf.build_model(text, tmp_path / "robot.urdf")
    assert capfd.readouterr().err == ""


# Each invalid element yourdfpy's validation refused when it ran on every load; the default
# checks (elregion's, then urdfdom's through Pinocchio) must refuse it too, naming the element.
YOURDFPY_REFUSES = [
    ("limit no effort", ' effort="50"', "", "no 'effort' attribute"),
    ("limit no velocity", ' velocity="5"', "", "no 'velocity' attribute"),
    ("limit no lower", f' lower="{-np.pi}"', "", "no 'lower' attribute"),
    ("limit no upper", f' upper="{np.pi}"', "", "no 'upper' attribute"),
    ("revolute without limit", _LIMIT, "", "revolute joint 'j1' has no <limit>"),
    ("joint without type", 'name="j1" type="revolute"', 'name="j1"', "type None"),
    ("unknown joint type", 'type="revolute"', 'type="hinge"', "type 'hinge'; valid types"),
    ("joint without name", '<joint name="j1"', "<joint", "a <joint> has no name"),
    ("link without name", '<link name="l1">', "<link>", "a <link> has no name"),
    ("joint without parent", '<parent link="base"/>', "", "parent link None"),
    ("joint without child", '<child link="l1"/>', "", "child link None"),
    ("empty geometry", _CYLINDER, "", "link 'l1' <visual> <geometry> holds nothing"),
    ("unknown shape", _CYLINDER, '<capsule radius="0.02" length="0.3"/>',
     "link 'l1' <visual> <geometry> holds <capsule>"),
    ("visual without geometry", f"<geometry>{_CYLINDER}</geometry>", "", "holds nothing"),
    ("cylinder without radius", _CYLINDER, '<cylinder length="0.3"/>', "no 'radius'"),
    ("cylinder radius not a number", _CYLINDER, '<cylinder radius="r" length="0.3"/>',
     "radius='r'"),
    ("box without size", _CYLINDER, "<box/>", "<box> has no 'size'"),
    ("sphere without radius", _CYLINDER, "<sphere/>", "<sphere> has no 'radius'"),
    ("mesh scale not numbers", _CYLINDER, '<mesh filename="a.stl" scale="1 x 1"/>',
     "scale='1 x 1'"),
    ("visual origin not numbers", '<visual><origin xyz="0.15', '<visual><origin xyz="a',
     "<visual> <origin> xyz="),
    ("mass not a number", '<mass value="1.0"/>', '<mass value="heavy"/>', "value='heavy'"),
    ("inertia not a number", 'ixx="1e-4"', 'ixx="big"', "ixx='big'"),
    ("axis not numbers", '<axis xyz="0 0 1"/>', '<axis xyz="0 0 z"/>', "<axis> xyz='0 0 z'"),
    ("origin with two angles", '<origin xyz="0.0 0 0" rpy="0 0 0"/>',
     '<origin xyz="0.0 0 0" rpy="0 0"/>', "rpy='0 0'"),
    ("mimic multiplier not a number", '<child link="l2"/>',
     '<child link="l2"/><mimic joint="j1" multiplier="x"/>', "multiplier='x'"),
    ("fixed joint limit without effort", '<child link="tool"/>',
     '<child link="tool"/><limit velocity="1"/>', "joint 'tool_joint' <limit> has no 'effort'"),
    ("calibration not a number", '<child link="l2"/>',
     '<child link="l2"/><calibration rising="x"/>', "rising='x'"),
    ("safety controller not a number", '<child link="l2"/>',
     '<child link="l2"/><safety_controller k_velocity="x"/>', "k_velocity='x'"),
]


@pytest.mark.parametrize(("case", "old", "new", "message"), YOURDFPY_REFUSES,
                         ids=[c[0] for c in YOURDFPY_REFUSES])
def test_default_checks_refuse_what_yourdfpy_refused(write_urdf, case, old, new, message) -> None:
    text = planar_urdf([0.3, 0.2])
    assert old in text, case
    path = write_urdf(text.replace(old, new, 1))
    with pytest.raises(elregion.MalformedURDF, match="yourdfpy"):
        urdf.validate_with_yourdfpy(path, path.read_text())
    with pytest.raises(elregion.MalformedURDF) as info:
        Robot.from_urdf(path)
    assert message in str(info.value)
    assert "\n" not in str(info.value)


# What urdfdom drops with a line on stderr while Pinocchio still builds a model: a massless
# link, a robot without its visual. Refused, naming the element.
URDFDOM_DROPS = [
    ("mass without value", '<mass value="1.0"/>', "<mass/>", "<mass> has no 'value'"),
    ("inertial without mass", '<mass value="1.0"/>', "", "<inertial> has no <mass>"),
    ("inertial without inertia", '<inertia ixx="1e-4"', '<moment ixx="1e-4"',
     "has no <inertia>"),
    ("inertia without ixy", 'ixy="0" ixz="0" iyy', 'ixz="0" iyy', "no 'ixy' attribute"),
    ("box with two sizes", _CYLINDER, '<box size="1 2"/>', "size='1 2': expected 3"),
    ("mesh without filename", _CYLINDER, "<mesh/>", "<mesh> has no 'filename'"),
    ("two shapes", _CYLINDER, _CYLINDER + '<sphere radius="0.1"/>', "exactly one of"),
    ("material without name", "</geometry></visual>",
     '</geometry><material><color rgba="1 0 0 1"/></material></visual>',
     "<material> without a name"),
    ("colour with three numbers", "</geometry></visual>",
     '</geometry><material name="m"><color rgba="1 0 0"/></material></visual>',
     "rgba='1 0 0': expected 4"),
    ("mimic without joint", '<child link="l2"/>', '<child link="l2"/><mimic multiplier="2"/>',
     "<mimic> has no 'joint'"),
    ("a cycle", '<parent link="l1"/>', '<parent link="l2"/>', "not connected to the base"),
]


@pytest.mark.parametrize(("case", "old", "new", "message"), URDFDOM_DROPS,
                         ids=[c[0] for c in URDFDOM_DROPS])
def test_what_urdfdom_would_drop_is_refused(write_urdf, case, old, new, message) -> None:
    text = planar_urdf([0.3, 0.2])
    assert old in text, case
    with pytest.raises(elregion.MalformedURDF) as info:
        Robot.from_urdf(write_urdf(text.replace(old, new, 1)))
    assert message in str(info.value)


# ----------------------------------------------------------------------------- rewrites
def test_continuous_joints_become_revolute(write_urdf) -> None:
    robot = Robot.from_urdf(write_urdf(planar_urdf([0.3, 0.2], joint_type="continuous")))
    assert robot.n == 2 and robot.model.nq == 2
    np.testing.assert_allclose(robot.upper, [np.pi, np.pi])


def test_continuous_joint_without_limit_keeps_no_effort_limit(write_urdf) -> None:
    # example-robot-data's bravo7 and tiago_dual: the rewrite once added a <limit> without
    # effort, which urdfdom refuses.
    text = planar_urdf([0.3, 0.2], joint_type="continuous")
    assert text.count('<limit effort="50" velocity="5"/>') == 2
    robot = Robot.from_urdf(write_urdf(text.replace('<limit effort="50" velocity="5"/>', "", 1)))
    assert robot.n == 2
    np.testing.assert_allclose(robot.effort, [np.inf, 50.0])
    np.testing.assert_allclose(robot.velocity_limit, [np.inf, 5.0])
    np.testing.assert_allclose(robot.lower, [-np.pi, -np.pi])


def test_joint_named_like_a_link_is_renamed(write_urdf) -> None:
    # SO-100 calls a link and a joint "gripper"; Pinocchio cannot look up either by name.
    text = planar_urdf([0.3, 0.2]).replace('name="j2"', 'name="l2"')
    robot = Robot.from_urdf(write_urdf(text))
    assert robot.joint_names == ["j1", "l2_joint"]
    assert "l2" in robot.frames


def test_document_text_is_plain_xml_for_pinocchio(write_urdf) -> None:
    text = planar_urdf([0.3, 0.2], joint_type="continuous").replace(
        "<link name=\"base\"/>", "<!-- a comment --><link name=\"base\"/>")
    doc = urdf.read_urdf(write_urdf(text))
    assert doc.name == "planar"
    assert "comment" not in doc.text and "<?xml" not in doc.text
    assert 'type="continuous"' not in doc.text and doc.text.count('type="revolute"') == 2


# ----------------------------------------------------------------------------- yourdfpy on demand
def test_default_load_imports_neither_yourdfpy_nor_trimesh() -> None:
    # In a child process: pytest's own process may have imported them for other tests.
    code = (
        "import sys\n"
        "from elregion.robot import Robot\n"
        f"Robot.from_urdf({str(EXO_URDF)!r})\n"
        "Robot.from_name('ur5')\n"
        "print(sorted(m for m in ('yourdfpy', 'trimesh') if m in sys.modules))\n"
        f"Robot.from_urdf({str(EXO_URDF)!r}, validate='full')\n"
        "print(sorted(m for m in ('yourdfpy', 'trimesh') if m in sys.modules))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split("\n")[:2] == ["[]", "['trimesh', 'yourdfpy']"]


def test_full_validation_is_asked_by_name(write_urdf) -> None:
    robot = Robot.from_urdf(EXO_URDF, validate="full")
    assert robot.joint_names == ["q1", "q2"]
    with pytest.raises(elregion.InvalidParameter, match="'basic' .* or 'full'"):
        Robot.from_urdf(EXO_URDF, validate="strict")


def test_full_validation_without_yourdfpy_names_the_extra(monkeypatch) -> None:
    """yourdfpy is the [urdf] extra: without it, validate="full" says how to get it."""
    monkeypatch.setitem(sys.modules, "yourdfpy", None)  # import yourdfpy -> ImportError
    with pytest.raises(ImportError, match=r"pip install 'elregion\[urdf\]'"):
        Robot.from_urdf(EXO_URDF, validate="full")
    assert Robot.from_urdf(EXO_URDF).n == 2  # the default checks do not need it


# ----------------------------------------------------------------------------- hostile input
def test_a_10_mb_comment_is_accepted(write_urdf) -> None:
    # yourdfpy's lxml parser refused text nodes over 10 MB ("Invalid input object: NoneType").
    text = planar_urdf([0.3, 0.2]).replace('<link name="base"/>',
                                           f"<!-- {'x' * 10_000_000} --><link name=\"base\"/>")
    robot = Robot.from_urdf(write_urdf(text))
    assert robot.n == 2 and robot.joint_names == ["j1", "j2"]


@pytest.mark.parametrize("encoding", ["ISO-8859-1", "UTF-16"])
def test_declared_encodings_are_read(tmp_path, encoding) -> None:
    text = planar_urdf([0.3, 0.2], name="bras_épaule").replace(
        '<?xml version="1.0"?>', f'<?xml version="1.0" encoding="{encoding}"?>')
    path = tmp_path / "arm.urdf"
    path.write_bytes(text.encode(encoding.lower()))  # Python's UTF-16 writes a BOM
    if encoding == "UTF-16":
        assert path.read_bytes()[:2] in (b"\xff\xfe", b"\xfe\xff")
    robot = Robot.from_urdf(path)
    assert robot.name == "bras_épaule" and robot.n == 2


def test_undeclared_latin_1_says_how_to_declare_it(tmp_path) -> None:
    path = tmp_path / "arm.urdf"
    path.write_bytes(planar_urdf([0.3, 0.2], name="bras_épaule").encode("latin-1"))
    with pytest.raises(elregion.MalformedURDF, match="0xe9 .* not UTF-8 .* encoding=") as info:
        Robot.from_urdf(path)
    assert "\n" not in str(info.value)


def test_a_300_character_file_name_is_a_clear_error(tmp_path) -> None:
    with pytest.raises(elregion.URDFNotFound, match="too long .* longest name 305"):
        Robot.from_urdf(tmp_path / ("a" * 300 + ".urdf"))


def test_urdf_text_instead_of_a_path_says_pass_a_path() -> None:
    text = planar_urdf([0.3, 0.2])
    with pytest.raises(elregion.InvalidParameter, match="not URDF text: pass a path") as info:
        Robot.from_urdf(text)
    assert len(str(info.value)) < 200
    with pytest.raises(elregion.InvalidParameter, match="str or os.PathLike"):
        Robot.from_urdf(42)


def test_special_files_are_not_read_as_urdf(tmp_path) -> None:
    with pytest.raises(elregion.URDFNotFound, match="not a file but a character device"):
        Robot.from_urdf("/dev/zero")
    fifo = tmp_path / "pipe.urdf"
    os.mkfifo(fifo)
    with pytest.raises(elregion.URDFNotFound, match="FIFO"):
        Robot.from_urdf(fifo)  # opening it would block until a writer came


def test_deep_nesting_is_refused_not_a_recursion_error(write_urdf) -> None:
    text = planar_urdf([0.3, 0.2]).replace("</robot>", "<a>" * 5000 + "</a>" * 5000 + "</robot>")
    with pytest.raises(elregion.MalformedURDF, match="nested .* deep"):
        Robot.from_urdf(write_urdf(text))


@pytest.fixture()
def mesh_urdf(tmp_path):
    """A planar arm whose first link's visual is the mesh file given."""

    def _make(target: str):
        text = planar_urdf([0.3, 0.2]).replace(_CYLINDER, f'<mesh filename="{target}"/>', 1)
        assert target in text
        path = tmp_path / "arm.urdf"
        path.write_text(text)
        return Robot.from_urdf(path)

    return _make


@pytest.mark.parametrize("kind", ["character device", "folder", "FIFO"])
def test_special_mesh_files_fail_in_one_line_without_reading(mesh_urdf, tmp_path, capfd,
                                                             kind) -> None:
    target = {"character device": "/dev/zero", "folder": str(tmp_path / "meshes.stl"),
              "FIFO": str(tmp_path / "pipe.stl")}[kind]
    if kind == "folder":
        os.mkdir(target)
    elif kind == "FIFO":
        os.mkfifo(target)
    robot = mesh_urdf(target)
    result: list[BaseException] = []
    # Reading a FIFO blocks until a writer comes: a regression would hang, not fail.
    worker = threading.Thread(target=lambda: result.append(_error_of(robot.visual_model)),
                              daemon=True)
    worker.start()
    worker.join(60)
    assert result, "visual_model() blocked"
    error = result[0]
    assert isinstance(error, elregion.MalformedURDF), error
    assert f"is a {kind}" in str(error) and "not a mesh file" in str(error)
    assert f"link 'l1' mesh {target!r}" in str(error)
    assert "\n" not in str(error)
    assert capfd.readouterr().err == ""


def _error_of(call) -> BaseException | None:
    try:
        call()
    except BaseException as e:  # noqa: BLE001 - handed to the test's thread
        return e
    return None


def test_a_mesh_the_loader_refuses_fails_in_one_line(mesh_urdf, tmp_path, capfd) -> None:
    bad = tmp_path / "garbage.stl"
    bad.write_bytes(b"\0" * 10)
    with pytest.raises(elregion.MalformedURDF, match="visual geometry") as info:
        mesh_urdf(str(bad)).visual_model()
    assert "\n" not in str(info.value)
    assert capfd.readouterr().err == ""


def test_missing_mesh_names_link_and_path(mesh_urdf) -> None:
    with pytest.raises(elregion.MalformedURDF,
                       match="link 'l1' mesh 'package://nowhere/arm.stl' is not found"):
        mesh_urdf("package://nowhere/arm.stl").visual_model()
    with pytest.raises(elregion.MalformedURDF, match="scheme 'http'"):
        mesh_urdf("http://example.com/arm.stl").visual_model()


def test_package_uris_are_resolved(tmp_path) -> None:
    # A URDF inside <pkg>/urdf/ that references package://<pkg>/meshes/...: resolved via parents.
    import shutil

    from example_robot_data import getModelPath

    src = getModelPath("ur_description/urdf/ur5_robot.urdf")
    pkg = tmp_path / "example-robot-data" / "robots" / "ur_description"
    shutil.copytree(f"{src}/ur_description/meshes/ur5/visual", pkg / "meshes" / "ur5" / "visual")
    (pkg / "urdf").mkdir(parents=True)
    shutil.copy(f"{src}/ur_description/urdf/ur5_robot.urdf", pkg / "urdf" / "ur5.urdf")
    robot = Robot.from_urdf(pkg / "urdf" / "ur5.urdf", task="position")
    visual = robot.visual_model()
    assert visual.ngeoms > 0
    mesh_paths = [g.meshPath for g in visual.geometryObjects]
    assert mesh_paths and all(p.startswith(str(tmp_path)) for p in mesh_paths)


# ----------------------------------------------------------------------------- size limits
def _refuse_pinocchio(monkeypatch) -> None:
    """Make any Pinocchio parse fail the test: the limits must act before it."""

    def forbidden(*args, **kwargs):
        raise AssertionError("Pinocchio was asked to parse a URDF over the limits")

    monkeypatch.setattr(urdf.pin, "buildModelFromXML", forbidden)


def test_a_100_joint_chain_is_refused_before_pinocchio(write_urdf, monkeypatch) -> None:
    _refuse_pinocchio(monkeypatch)
    path = write_urdf(planar_urdf([0.01] * 100))
    start = time.perf_counter()
    with pytest.raises(URDFTooLarge, match="more than 64 moving joints .* MAX_JOINTS = 64"):
        Robot.from_urdf(path)
    assert time.perf_counter() - start < 10  # it printed nothing for 400 s before


def test_a_1000_joint_chain_and_a_deep_fixed_chain_are_refused(write_urdf, monkeypatch) -> None:
    # A 1000-joint chain needs tens of GB in Pinocchio; 5000 fixed links overflow urdfdom's stack.
    _refuse_pinocchio(monkeypatch)
    with pytest.raises(URDFTooLarge, match="MAX_LINKS = 1000"):
        Robot.from_urdf(write_urdf(planar_urdf([0.01] * 1000)))
    links = "".join(f'<link name="f{i}"/><joint name="g{i}" type="fixed"><parent link="f{i - 1}"/>'
                    f'<child link="f{i}"/></joint>' for i in range(1, 5000))
    text = planar_urdf([0.3]).replace("</robot>", '<link name="f0"/><joint name="g0" '
                                      'type="fixed"><parent link="tool"/><child link="f0"/>'
                                      f"</joint>{links}</robot>")
    with pytest.raises(URDFTooLarge, match="5003 links .* MAX_LINKS"):
        Robot.from_urdf(write_urdf(text, name="deep.urdf"))


def test_a_humanoid_sized_tree_is_accepted(write_urdf) -> None:
    # Many moving joints in all (48 in TIAGo, 101 in TIAGo dual), few on each chain.
    text = planar_urdf([0.3, 0.2, 0.1])
    for arm in range(80):
        text = text.replace("</robot>", f'<link name="b{arm}"><inertial><mass value="1"/>'
                            f'{_INERTIA}</inertial></link><joint name="k{arm}" type="revolute">'
                            f'<parent link="base"/><child link="b{arm}"/>{_LIMIT}</joint></robot>')
    robot = Robot.from_urdf(write_urdf(text), frame="tool")
    assert robot.joint_names == ["j1", "j2", "j3"]


def test_a_file_over_the_byte_limit_is_refused_unread(write_urdf, monkeypatch) -> None:
    monkeypatch.setattr(urdf, "MAX_URDF_BYTES", 1000)
    path = write_urdf(planar_urdf([0.3, 0.2]))
    assert path.stat().st_size > 1000
    with pytest.raises(URDFTooLarge, match=r"\d+ bytes, more than MAX_URDF_BYTES = 1000"):
        Robot.from_urdf(path)


def test_limits_are_documented_module_constants() -> None:
    assert urdf.MAX_URDF_BYTES >= 16 * 2**20  # a 10 MB comment fits
    assert 40 <= urdf.MAX_JOINTS < 100  # a humanoid's chains fit, a 100-joint chain does not
    assert 200 <= urdf.MAX_LINKS <= 2000
    for name in ("MAX_URDF_BYTES", "MAX_LINKS", "MAX_JOINTS"):
        assert name in urdf.__doc__


# ----------------------------------------------------------------------------- mimic joints
def test_a_held_mimic_joint_follows_the_joint_it_mimics(write_urdf) -> None:
    # Locking j2 holds its mimic j3 too, at q3 = 0.5 q2 + 0.1 (not at q3 = 0).
    robot = Robot.from_urdf(write_urdf(mimic_arm()), lock=["j2"])
    assert robot.joint_names == ["j1"]
    q1 = 0.4
    p, _ = robot.frame_pose(np.array([q1]))
    q2, q3 = 0.0, 0.5 * 0.0 + 0.1
    x = 0.3 * np.cos(q1) + 0.2 * np.cos(q1 + q2) + 0.1 * np.cos(q1 + q2 + q3)
    y = 0.3 * np.sin(q1) + 0.2 * np.sin(q1 + q2) + 0.1 * np.sin(q1 + q2 + q3)
    np.testing.assert_allclose(p[:2], [x, y], atol=1e-12)


def test_a_controlled_mimic_joint_is_refused_with_the_reason(write_urdf) -> None:
    with pytest.raises(MimicJointError) as info:
        Robot.from_urdf(write_urdf(mimic_arm()))
    message = str(info.value)
    assert "mimic joint 'j3'" in message and "mimics 'j2'" in message
    assert "q = 0.5·q_j2 + 0.1" in message and "lock 'j2' to hold both" in message
    assert isinstance(info.value, elregion.RobotLoadError)


def test_a_mimic_joint_cannot_be_held_while_its_joint_moves_the_frame(write_urdf) -> None:
    with pytest.raises(MimicJointError, match="cannot lock mimic joint 'j3' while 'j2'"):
        Robot.from_urdf(write_urdf(mimic_arm()), lock=["j3"])


def test_a_mimic_joint_off_the_chain_is_held(write_urdf) -> None:
    # A gripper's mimicking finger (Panda's panda_finger_joint2) does not move the tool frame.
    text = mimic_arm().replace("</robot>", '<link name="finger"><inertial><mass value="0.1"/>'
                               f'{_INERTIA}</inertial></link><joint name="jf" type="prismatic">'
                               '<parent link="l2"/><child link="finger"/><limit lower="0" '
                               'upper="0.04" effort="5" velocity="1"/><mimic joint="j1"/>'
                               "</joint></robot>")
    robot = Robot.from_urdf(write_urdf(with_tip_on_l2(text)), frame="l2_tip")
    assert robot.joint_names == ["j1", "j2"]


def test_a_mimic_of_a_missing_joint_is_held_or_refused(write_urdf) -> None:
    # alex_psyonic_hands' fingers mimic "index_q1", a joint the file does not have.
    text = mimic_arm(target="index_q1")
    held = Robot.from_urdf(write_urdf(with_tip_on_l2(text)), frame="l2_tip")
    assert held.joint_names == ["j1", "j2"]
    with pytest.raises(MimicJointError, match="'j3' .* mimics 'index_q1', which is not"):
        Robot.from_urdf(write_urdf(text))


def test_a_mimic_pinocchio_cannot_order_is_uncoupled(write_urdf) -> None:
    # Pinocchio adds joints in urdfdom's order (by name): "a_mimic" comes before "z_primary",
    # which it cannot follow then. Both joints turn about z, each carrying a tool 0.1 m out.
    parts = ['<robot name="r"><link name="base"/>']
    for side, joint, mimic in (("a", "a_mimic", '<mimic joint="z_primary"/>'),
                               ("z", "z_primary", "")):
        parts.append(f'<link name="{side}"><inertial><origin xyz="0.05 0 0"/><mass value="1"/>'
                     f'{_INERTIA}</inertial></link><link name="{side}_tool"/>'
                     f'<joint name="{joint}" type="revolute"><parent link="base"/>'
                     f'<child link="{side}"/><axis xyz="0 0 1"/>{_LIMIT}{mimic}</joint>'
                     f'<joint name="{side}_fix" type="fixed"><parent link="{side}"/>'
                     f'<child link="{side}_tool"/><origin xyz="0.1 0 0"/></joint>')
    path = write_urdf("".join(parts) + "</robot>")
    robot = Robot.from_urdf(path, frame="z_tool")
    assert robot.joint_names == ["z_primary"]
    with pytest.raises(MimicJointError, match="'a_mimic' .* Pinocchio cannot couple"):
        Robot.from_urdf(path, frame="a_tool")


def test_real_mimic_grippers_still_load() -> None:
    panda = Robot.from_name("panda")
    assert panda.n == 7 and all("finger" not in j for j in panda.joint_names)
    baxter = Robot.from_name("baxter")  # its default frame sits on a mimicking finger
    assert "r_gripper_r_finger_joint" not in baxter.joint_names and baxter.n == 7


# ----------------------------------------------------------------------------- massless links
def _massless_tip(mass: str) -> str:
    text = planar_urdf([0.3, 0.2])
    start = text.index('<link name="l2">')
    link = text[start:text.index("</link>", start)]
    inertia = link[link.index("<inertia "):link.index("/>", link.index("<inertia ")) + 2]
    new = link.replace('<mass value="1.0"/>', f'<mass value="{mass}"/>').replace(
        inertia, '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>')
    assert new != link
    return text.replace(link, new)


def test_a_massless_moving_link_is_refused_by_name(write_urdf) -> None:
    with pytest.raises(MasslessLink) as info:
        Robot.from_urdf(write_urdf(_massless_tip("0")))
    assert info.value.link == "l2" and info.value.joint == "j2"
    assert "link 'l2'" in str(info.value) and "M is singular" in str(info.value)
    # A tip link without an <inertial> at all (bravo7's finger) is the same.
    text = planar_urdf([0.3, 0.2])
    start = text.index("<inertial>", text.index('<link name="l2">'))
    bare = text[:start] + text[text.index("</inertial>", start) + len("</inertial>"):]
    with pytest.raises(MasslessLink, match="link 'l2'"):
        Robot.from_urdf(write_urdf(bare, name="bare.urdf"))


def test_a_tiny_mass_is_accepted(write_urdf) -> None:
    robot = Robot.from_urdf(write_urdf(_massless_tip("1e-6")))
    M = robot.mass_matrix(np.array([0.3, 0.7]))
    assert np.linalg.eigvalsh(M)[0] > 0


def test_a_massless_link_carrying_mass_is_accepted(write_urdf) -> None:
    text = planar_urdf([0.3, 0.2, 0.2], masses=[1.0, 0.0, 1.0])
    robot = Robot.from_urdf(write_urdf(text))
    assert robot.n == 3


# ----------------------------------------------------------------------------- the command line
@pytest.mark.parametrize("case", ["mimic", "massless", "too many joints", "text as path",
                                  "long name"])
def test_command_line_gives_one_line_and_exit_2(tmp_path, case) -> None:
    path = tmp_path / "arm.urdf"
    texts = {"mimic": mimic_arm(), "massless": _massless_tip("0"),
             "too many joints": planar_urdf([0.01] * 100)}
    if case in texts:
        path.write_text(texts[case])
    arg = {"text as path": planar_urdf([0.3]), "long name": str(tmp_path / ("a" * 300))}
    fragment = {"mimic": "mimic joint 'j3'", "massless": "link 'l2'",
                "too many joints": "MAX_JOINTS", "text as path": "pass a path",
                "long name": "too long"}[case]
    assert_one_line_exit_2(run_cli("singularities", "--urdf", arg.get(case, str(path))),
                           fragment)


# ----------------------------------------------------------------------------- threads
def test_loading_in_threads_leaves_stderr_alone() -> None:
    # The urdfdom capture redirects fd 2, which the whole process shares: only the main thread
    # may do it, so threads (Dask workers, notebooks) loading robots cannot swap stderr away.
    # In a child process, since pytest's own capture of fd 2 hides the swap.
    code = (
        "import os\n"
        "from concurrent.futures import ThreadPoolExecutor\n"
        "from elregion.robot import Robot\n"
        "before = os.fstat(2)\n"
        "with ThreadPoolExecutor(4) as pool:\n"
        "    robots = list(pool.map(lambda _: Robot.from_name('ur5'), range(40)))\n"
        "after = os.fstat(2)\n"
        "assert all(r.n == 6 for r in robots)\n"
        "print((after.st_dev, after.st_ino) == (before.st_dev, before.st_ino))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, cwd=EXO_URDF.parents[2])
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "True"


def test_a_task_frame_on_the_last_joints_axis_is_refused(write_urdf) -> None:
    # l2's frame sits at j2's origin, on its axis: j2 never moves it (a pendulum's link2).
    path = write_urdf(planar_urdf([0.3, 0.2]))
    with pytest.raises(FrameDoesNotMove) as info:
        Robot.from_urdf(path, frame="l2")
    assert info.value.frame == "l2" and info.value.joint == "j2"
    assert "--frame" in str(info.value)
    assert Robot.from_urdf(path, frame="tool").n == 2  # the tip moves with both
