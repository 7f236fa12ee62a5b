"""Robot layer: the paper's kinematics, Pinocchio's dynamics identities, derivatives, task spaces.

Reading and checking URDF files is tested in test_urdf.py.
"""

from __future__ import annotations

import sys
import threading

import numpy as np
import pytest

import elregion
from elregion import Robot
from elregion.singular.discovery import find_singular_sets
from tests.conftest import EXO_URDF, planar_urdf

L1, L2 = 0.27, 0.34
H = 1e-6


def random_states(robot: Robot, rng: np.random.Generator, k: int = 5):
    for _ in range(k):
        q = rng.uniform(robot.sample_lower, robot.sample_upper)
        dq = rng.normal(size=robot.n)
        yield q, dq


# ----------------------------------------------------------------------------- the exoskeleton
def test_exo_loads_with_paper_geometry(exo: Robot) -> None:
    assert exo.joint_names == ["q1", "q2"]
    assert exo.frame == "tool"
    assert exo.task.kind == "position"
    assert exo.task.axes == ("x", "z")
    np.testing.assert_allclose(exo.effort, [40.0, 40.0])
    np.testing.assert_allclose(exo.lower, [-np.pi, -np.pi])
    np.testing.assert_allclose(exo.upper, [np.pi, np.pi])
    p, _ = exo.frame_pose(np.zeros(2))
    np.testing.assert_allclose(p, [L1 + L2, 0.0, 0.0], atol=1e-12)


def test_exo_urdf_numbers_match_its_readme(exo: Robot) -> None:
    masses = [exo.model.inertias[i].mass for i in (1, 2)]
    np.testing.assert_allclose(masses, [2.1, 1.65])
    np.testing.assert_allclose(exo.model.inertias[1].lever, [0.436 * L1, 0, 0], atol=1e-5)
    np.testing.assert_allclose(exo.model.inertias[2].lever, [0.682 * L2, 0, 0], atol=1e-5)
    np.testing.assert_allclose(
        exo.model.inertias[1].inertia[2, 2], 2.1 * (0.322 * L1) ** 2, rtol=1e-4
    )
    np.testing.assert_allclose(
        exo.model.inertias[2].inertia[2, 2], 1.65 * (0.468 * L2) ** 2, rtol=1e-4
    )


def test_exo_jacobian_is_paper_eq7(exo: Robot, rng: np.random.Generator) -> None:
    for q, _ in random_states(exo, rng, 20):
        q1, q2 = q
        expected = np.array(
            [
                [-L1 * np.sin(q1) - L2 * np.sin(q1 + q2), -L2 * np.sin(q1 + q2)],
                [L1 * np.cos(q1) + L2 * np.cos(q1 + q2), L2 * np.cos(q1 + q2)],
            ]
        )
        J = exo.jacobian(q)
        np.testing.assert_allclose(J, expected, atol=1e-12)
        np.testing.assert_allclose(np.linalg.det(J), L1 * L2 * np.sin(q2), atol=1e-12)


def test_exo_gravity_loads_both_joints(exo: Robot) -> None:
    G = exo.gravity(np.array([0.0, 0.0]))
    # Arm horizontal: both joints hold the weight of what lies beyond them.
    g = 9.81
    expected_elbow = 1.65 * g * 0.682 * L2
    expected_shoulder = 2.1 * g * 0.436 * L1 + 1.65 * g * (L1 + 0.682 * L2)
    np.testing.assert_allclose(G, [expected_shoulder, expected_elbow], rtol=1e-3)
    # Hanging straight down: no gravity torque.
    np.testing.assert_allclose(exo.gravity(np.array([-np.pi / 2, 0.0])), 0.0, atol=1e-12)


def test_exo_pose_task_is_planar(exo: Robot) -> None:
    pose = Robot.from_urdf(EXO_URDF, task="pose")
    assert pose.task.axes == ("x", "z", "ry")
    assert pose.task.dim == 3


# ----------------------------------------------------------------------------- identities
@pytest.fixture(params=["exo", "ur5", "panda", "ur5_position", "panda_position"])
def any_robot(request, exo, ur5, panda) -> Robot:
    if request.param == "ur5_position":
        return Robot.from_name("ur5", task="position")
    if request.param == "panda_position":
        return Robot.from_name("panda", task="position")
    return {"exo": exo, "ur5": ur5, "panda": panda}[request.param]


def test_mdot_minus_2c_is_skew_symmetric(any_robot: Robot, rng: np.random.Generator) -> None:
    for q, dq in random_states(any_robot, rng):
        h = 1e-6
        Mdot = (any_robot.mass_matrix(q + h * dq) - any_robot.mass_matrix(q - h * dq)) / (2 * h)
        S = Mdot - 2 * any_robot.coriolis(q, dq)
        np.testing.assert_allclose(S, -S.T, atol=1e-6)


def test_dynamics_terms_equal_rnea(any_robot: Robot, rng: np.random.Generator) -> None:
    for q, dq in random_states(any_robot, rng):
        ddq = rng.normal(size=any_robot.n)
        t = any_robot.update(q, dq)
        np.testing.assert_allclose(t.M, t.M.T, atol=0)
        assert np.all(np.linalg.eigvalsh(t.M) > 0)
        np.testing.assert_allclose(
            t.M @ ddq + t.C @ dq + t.G, any_robot.inverse_dynamics(q, dq, ddq), atol=1e-9
        )
        # aba inverts rnea
        tau = any_robot.inverse_dynamics(q, dq, ddq)
        np.testing.assert_allclose(any_robot.forward_dynamics(q, dq, tau), ddq, atol=1e-8)


def test_jacobian_matches_finite_differences(any_robot: Robot, rng: np.random.Generator) -> None:
    for q, dq in random_states(any_robot, rng):
        t = any_robot.update(q, dq, dynamics=False)
        # Position rows: derivative of the position; orientation rows: L * log(R(q+h) R(q-h)^T)/2h.
        p1, R1 = any_robot.frame_pose(q + H * dq)
        p0, R0 = any_robot.frame_pose(q - H * dq)
        fd = any_robot.task_error(p1, R1, p0, R0) / (2 * H)
        np.testing.assert_allclose(t.J @ dq, fd, atol=1e-6)


def test_jacobian_dot_matches_finite_differences(
    any_robot: Robot, rng: np.random.Generator
) -> None:
    for q, dq in random_states(any_robot, rng):
        dJ = any_robot.update(q, dq, dynamics=False).dJ
        fd = (any_robot.jacobian(q + H * dq) - any_robot.jacobian(q - H * dq)) / (2 * H)
        np.testing.assert_allclose(dJ, fd, atol=1e-5)


def test_kinematic_hessian_layout_matches_finite_differences(
    any_robot: Robot, rng: np.random.Generator
) -> None:
    for q, _ in random_states(any_robot, rng, 3):
        Hs = any_robot.kinematic_hessian(q)
        assert Hs.shape == (any_robot.task.dim, any_robot.n, any_robot.n)
        for k in range(any_robot.n):
            e = np.zeros(any_robot.n)
            e[k] = H
            fd = (any_robot.jacobian(q + e) - any_robot.jacobian(q - e)) / (2 * H)
            np.testing.assert_allclose(Hs[:, :, k], fd, atol=1e-5)


def test_mass_scale_changes_dynamics_not_kinematics(exo: Robot) -> None:
    heavy = exo.with_mass_scale(1.2)
    q = np.array([0.3, 0.7])
    np.testing.assert_allclose(heavy.gravity(q), 1.2 * exo.gravity(q), rtol=1e-12)
    np.testing.assert_allclose(heavy.mass_matrix(q), 1.2 * exo.mass_matrix(q), rtol=1e-12)
    np.testing.assert_allclose(heavy.jacobian(q), exo.jacobian(q))
    assert heavy.mass_scale == pytest.approx(1.2)
    assert exo.mass_scale == 1.0
    with pytest.raises(elregion.InvalidParameter, match="mass scale"):
        exo.with_mass_scale(0.0)


# ----------------------------------------------------------------------------- reduction and frames
def test_ur5_and_panda_default_frames_and_locking(ur5: Robot, panda: Robot) -> None:
    assert ur5.frame == "tool0" and ur5.n == 6
    assert panda.frame == "panda_hand_tcp"
    assert panda.n == 7  # the fingers do not move the hand: locked out
    assert all("finger" not in j for j in panda.joint_names)
    assert ur5.task.kind == "pose" and ur5.task.dim == 6  # 6 joints or more: pose by default


def test_lock_reduces_the_model() -> None:
    robot = Robot.from_name("ur5", lock=["wrist_3_joint"], task="position")
    assert robot.n == 5
    assert "wrist_3_joint" not in robot.joint_names
    with pytest.raises(elregion.InvalidParameter, match="lock"):
        Robot.from_name("ur5", lock=["no_such_joint"])


def test_unknown_frame_lists_frames() -> None:
    with pytest.raises(elregion.FrameNotFound) as info:
        Robot.from_urdf(EXO_URDF, frame="gripper")
    assert "tool" in info.value.frames
    assert "unknown frame 'gripper'" in str(info.value)
    assert "forearm" in str(info.value)
    assert isinstance(info.value, LookupError)


def test_unknown_robot_lists_names() -> None:
    with pytest.raises(elregion.UnknownRobot) as info:
        Robot.from_name("ur55")
    assert "ur5" in info.value.names and "exo2dof" in info.value.names
    assert "unknown robot 'ur55'" in str(info.value)


def test_every_example_robot_name_reads_its_own_urdf() -> None:
    # example-robot-data registers "ur3" with its UR5 loader: ur3 was the UR5 by another name.
    import os

    from example_robot_data.robots_loader import ROBOTS

    from elregion.robot.names import example_robot_loader

    files: dict[str, list[str]] = {}
    for name in ROBOTS:
        loader = example_robot_loader(name)
        if loader.urdf_filename and not loader.free_flyer:  # the names elregion loads
            path = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
            files.setdefault(path, []).append(name)
    assert {p: n for p, n in files.items() if len(n) > 1} == {}
    assert example_robot_loader("ur3").urdf_filename == "ur3_robot.urdf"


def test_ur3_is_the_ur3() -> None:
    ur3, ur5 = Robot.from_name("ur3"), Robot.from_name("ur5")
    assert ur3.name == "ur3" and ur3.model.name == "ur3" and ur5.model.name == "ur5"
    # The UR3's upper arm is 0.24365 m, the UR5's 0.425 m (their URDFs' elbow joints).
    elbow = [ur3.model.getJointId("elbow_joint"), ur5.model.getJointId("elbow_joint")]
    lengths = [r.model.jointPlacements[j].translation[2] for r, j in zip((ur3, ur5), elbow)]
    assert lengths == pytest.approx([0.24365, 0.425])


def test_floating_base_robot_by_name_is_refused() -> None:
    with pytest.raises(elregion.FloatingBaseError, match="floating base"):
        Robot.from_name("go1")


def test_bundled_exo_by_name(exo: Robot) -> None:
    robot = Robot.from_name("exo2dof")
    assert robot.name == "exo2dof"
    np.testing.assert_allclose(
        robot.jacobian(np.array([0.1, 0.2])), exo.jacobian(np.array([0.1, 0.2]))
    )


def test_repr_names_the_robot(exo: Robot) -> None:
    text = repr(exo)
    assert "exo2dof" in text and "tool" in text and "position(x, z)" in text


def test_check_configuration(exo: Robot) -> None:
    np.testing.assert_allclose(exo.check_configuration([0.1, 0.2]), [0.1, 0.2])
    with pytest.raises(elregion.InvalidParameter, match="2 values"):
        exo.check_configuration([0.1, 0.2, 0.3])
    with pytest.raises(elregion.InvalidParameter, match="outside"):
        exo.check_configuration([0.1, 4.0])
    with pytest.raises(elregion.InvalidParameter, match="finite"):
        exo.check_configuration([0.1, float("nan")])


# ----------------------------------------------------------------------------- unseen arms
def test_unseen_planar_arm_finds_its_plane(write_urdf) -> None:
    robot = Robot.from_urdf(write_urdf(planar_urdf([0.4, 0.3, 0.2], offsets=[0.2, -0.3, 0.1])))
    assert robot.task.axes == ("x", "y")  # joints about z: the arm moves in the x-y plane
    assert robot.n == 3


def test_tilted_plane_gets_its_own_axes(write_urdf) -> None:
    robot = Robot.from_urdf(write_urdf(planar_urdf([0.4, 0.3], axis="0 0.6 0.8")))
    assert robot.task.dim == 2
    assert robot.task.axes == ("u1", "u2")
    # The selection rows are orthonormal and orthogonal to the joint axis.
    S = robot.task.selection[:, :3]
    np.testing.assert_allclose(S @ S.T, np.eye(2), atol=1e-9)
    np.testing.assert_allclose(S @ np.array([0, 0.6, 0.8]), 0, atol=1e-9)


# ----------------------------------------------------------------------------- one-joint robots
_INERTIA = '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'


def test_one_joint_robots(write_urdf) -> None:
    slider = (
        '<robot name="slider"><link name="base"/><link name="cart"><inertial><mass value="1"/>'
        f'{_INERTIA}</inertial></link><joint name="s" type="prismatic"><parent link="base"/>'
        '<child link="cart"/><axis xyz="1 0 0"/>'
        '<limit lower="-0.5" upper="0.5" effort="50" velocity="1"/></joint></robot>'
    )
    robot = Robot.from_urdf(write_urdf(slider))
    assert robot.n == 1 and robot.task.axes == ("x",)
    terms = robot.update(np.array([0.1]), np.array([0.2]))
    assert terms.J.shape == (1, 1) and terms.dJ.shape == (1, 1)
    np.testing.assert_allclose(terms.J, [[1.0]])
    # A 1R arm cannot follow a planar position: refused with the reason, not a LinAlgError.
    pendulum = Robot.from_urdf(write_urdf(planar_urdf([0.3]), name="pendulum.urdf"))
    assert pendulum.task.dim == 2 > pendulum.n
    with pytest.raises(elregion.InvalidParameter, match="n >= m"):
        pendulum.require_task_rank()
    with pytest.raises(elregion.InvalidParameter, match="n >= m"):
        find_singular_sets(pendulum)




def test_threads_sharing_one_robot_get_their_own_jacobians() -> None:
    # A Jacobian is two Pinocchio calls on a workspace (the joints', then the frame's); with one
    # workspace per robot, another thread could compute at its own q in between (found by the
    # cache's concurrent-writers test, whose check of each set then failed).
    robot = Robot.from_name("exo2dof")
    qs = [np.array([0.3, 0.5]), np.array([1.0, -2.0]), np.array([-0.7, 2.9]), np.array([2.0, 0.1])]
    expected = [robot.jacobian(q) for q in qs]
    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads as often as Python allows
    wrong = []
    try:
        def work(k: int) -> None:
            for _ in range(3000):
                if not np.array_equal(robot.jacobian(qs[k]), expected[k]):
                    wrong.append(k)

        threads = [threading.Thread(target=work, args=(k,)) for k in range(len(qs))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(old)
    assert wrong == []
