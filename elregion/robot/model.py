"""The robot layer's model: a fixed-base robot and its kinematics and dynamics.

A :class:`Robot` is a fixed-base serial chain loaded from a URDF file (or from an
example-robot-data name), reduced to the joints that move a chosen task frame, with a task space
(frame position, or full pose with the angular rows scaled by a characteristic length). At a state
``(q, dq)`` it gives the inertia matrix M, the Coriolis matrix C, the gravity torque G, the task
Jacobian J, its time derivative J̇, forward kinematics and the kinematic Hessian ∂J/∂q.

The robot layer (this module, :mod:`elregion.robot.urdf` that reads the files and
:mod:`elregion.robot.task_space`) is the one place in elregion that calls Pinocchio; everything else
is a function of what it returns.
"""

from __future__ import annotations

import copy
import os
import threading
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from elregion.exceptions import (
    FrameNotFound,
    InvalidParameter,
    NoActuatedJoints,
)
from elregion.resources import bundled_robots
from elregion.robot import urdf
from elregion.robot.model_checks import check_frame_moves, check_inertia
from elregion.robot.names import known_robot_names
from elregion.robot.task_space import (
    TaskSpace,
    axis_rows,
    default_frame,
    joints_to_lock,
    make_task_space,
)

__all__ = ["Robot", "TaskSpace", "Terms", "known_robot_names"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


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
    configuration, so ``n`` below is the number of joints that remain. A mimic joint follows
    the joint it mimics: locking that joint holds both.

    Attributes:
        name: Robot name (URDF ``<robot name>`` or the example-robot-data name).
        urdf_path: Path of the URDF file.
        frame: Name of the task frame.
        task: The task space.
        joint_names: Names of the n joints, in Pinocchio's order.
        lower: Joint lower position limits, shape (n,) [rad or m].
        upper: Joint upper position limits, shape (n,) [rad or m].
        effort: Joint effort limits [N·m or N], shape (n,); ``inf`` where the URDF gives none
            (or 0).
        velocity_limit: Joint velocity limits, shape (n,) [rad/s or m/s]; ``inf`` where the
            URDF gives none (or 0).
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
        uncoupled_mimics: dict[str, str] | None = None,
    ) -> None:
        """Reduce ``full_model`` to the joints that move ``frame``; see :meth:`from_urdf`.

        ``uncoupled_mimics`` maps the joints the URDF declares mimic but ``full_model`` moves on
        their own to why (:func:`elregion.robot.urdf.build_document_model`): they may be held, not
        controlled.

        Raises:
            FrameNotFound: ``frame`` is not in the model.
            InvalidParameter: A bad ``task``, ``lock``, ``length`` or ``q_reference``.
            NoActuatedJoints: No joint moves the frame.
            MimicJointError: A mimic joint would be a controlled joint.
            MasslessLink: A moving link without mass makes M singular.
            FrameDoesNotMove: A controlled joint never moves the frame.
        """
        self.name = name
        self.urdf_path = urdf_path
        self._urdf_text = urdf_text
        self._package_dirs = package_dirs or []
        self._full_model = full_model
        self.mass_scale = 1.0
        self._reach: float | None = None

        frames = [f.name for f in full_model.frames]
        frame = frame or default_frame(full_model)
        if not full_model.existFrame(frame):
            raise FrameNotFound(frame, frames)
        q_ref = np.asarray(
            q_reference if q_reference is not None else pin.neutral(full_model), dtype=float
        )
        if q_ref.shape != (full_model.nq,):
            raise InvalidParameter("q_reference", q_ref.tolist(), f"{full_model.nq} values, one "
                                   "per joint of the full model (mimic joints excepted)")
        q_ref = np.clip(q_ref, full_model.lowerPositionLimit, full_model.upperPositionLimit)
        self._lock_ids = joints_to_lock(full_model, frame, lock, uncoupled_mimics or {})
        self._q_reference_full = q_ref
        model = (
            pin.buildReducedModel(full_model, self._lock_ids, q_ref)
            if self._lock_ids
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
        self._per_thread = threading.local()  # Pinocchio's workspace of each thread (data)
        self.frame = frame
        self.frame_id = model.getFrameId(frame)
        self.joint_names = list(model.names)[1:]
        self.n = model.nv
        self.lower = model.lowerPositionLimit.copy()
        self.upper = model.upperPositionLimit.copy()
        effort, velocity = model.effortLimit.copy(), model.velocityLimit.copy()
        self.effort = np.where(effort > 0, effort, np.inf)
        self.velocity_limit = np.where(velocity > 0, velocity, np.inf)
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
        self._tril = np.tril_indices(self.n, -1)
        check_inertia(self)
        self.task = self._make_task(task, length)
        self._scaled_selection = self.task.selection @ np.diag(
            [1.0, 1.0, 1.0, self.task.length, self.task.length, self.task.length]
        )
        self._position_selection = self.task.selection[:, :3]
        self._fast_rows = axis_rows(self.task.selection)
        self._row_scale = np.where(np.arange(6) >= 3, self.task.length, 1.0)[
            self._fast_rows if self._fast_rows is not None else slice(0, 0)
        ][:, None]
        self._visual_model: pin.GeometryModel | None = None
        check_frame_moves(self)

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
        validate: str = "basic",
    ) -> Robot:
        """Load a fixed-base robot from a URDF file.

        Args:
            path: URDF file (a path: URDF text is refused). ``package://`` mesh paths are looked
                up in the file's parent folders, ``ROS_PACKAGE_PATH`` and example-robot-data.
            frame: Task frame name; default: the tool frame at the end of the deepest chain.
            task: ``"position"`` or ``"pose"``; default: pose for robots with 6 or more joints
                moving the frame, position otherwise.
            lock: Further joint names to lock at the reference configuration.
            length: Characteristic length L [m] for the angular rows of a pose task; default:
                half the largest distance of the frame from the base over random configurations.
            q_reference: Full-model configuration at which locked joints are held, shape (nq,)
                (coupled mimic joints have no entry).
            validate: ``"basic"``: elregion's and urdfdom's checks; ``"full"``: also yourdfpy's
                (imports yourdfpy and trimesh, about a second; the ``[urdf]`` extra installs them).

        Raises:
            URDFNotFound: The file does not exist or cannot be read.
            URDFTooLarge: The file exceeds a size limit.
            MalformedURDF: It is not valid XML or not a valid URDF.
            FloatingBaseError: The robot has a floating or planar root joint.
            NoActuatedJoints: No joint moves the frame.
            FrameNotFound: ``frame`` is not in the model.
            MimicJointError: A mimic joint would be a controlled joint.
            MasslessLink: A moving link without mass makes M singular.
            FrameDoesNotMove: A controlled joint never moves the frame.
            InvalidParameter: ``path`` is not a path (URDF text), or a bad ``task``,
                ``lock``, ``length``, ``q_reference`` or ``validate``.
            ImportError: ``validate="full"`` without yourdfpy installed (``pip install
                'elregion[urdf]'``).
        """
        doc = urdf.read_urdf(path, validate=validate)
        return cls._from_document(doc, *urdf.build_document_model(doc), frame=frame, task=task,
                                  lock=lock, length=length, q_reference=q_reference)

    @classmethod
    def _from_document(cls, doc: urdf.URDFDocument, full: pin.Model,
                       uncoupled_mimics: dict[str, str], **options) -> Robot:
        return cls(full_model=full, urdf_text=doc.text, urdf_path=doc.path, name=doc.name,
                   package_dirs=urdf.package_dirs(doc.path), uncoupled_mimics=uncoupled_mimics,
                   **options)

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
        from elregion.robot.names import example_robot, resolve_name

        name = resolve_name(name)
        bundled = bundled_robots()
        if name in bundled:
            robot = cls.from_urdf(bundled[name], frame=frame, task=task, lock=lock, length=length)
            robot.name = name
            return robot
        doc, full, uncoupled, q_ref = example_robot(name)
        robot = cls._from_document(doc, full, uncoupled, frame=frame, task=task, lock=lock,
                                   length=length, q_reference=q_ref)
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
        other.mass_scale = self.mass_scale * scale
        return other

    def _make_task(self, task: str | None, length: float | None) -> TaskSpace:
        """The task space from the frame Jacobians at 32 random configurations."""
        rng = np.random.default_rng(12345)
        jacobians, reach = [], 0.0
        for q in rng.uniform(self.sample_lower, self.sample_upper, size=(32, self.n)):
            pin.computeJointJacobians(self.model, self.data, q)
            pin.updateFramePlacement(self.model, self.data, self.frame_id)
            jacobians.append(self._frame_jacobian())
            reach = max(reach, float(np.linalg.norm(self.data.oMf[self.frame_id].translation)))
        return make_task_space(task, length, self.n, self.frame, jacobians, reach)

    # ------------------------------------------------------------------ queries
    @property
    def data(self) -> pin.Data:
        """Pinocchio's workspace of :attr:`model` for the calling thread.

        Each thread has its own: Pinocchio's algorithms write their results into it, and a
        Jacobian is two calls (the joints', then the frame's), between which another thread
        sharing one workspace could compute at another configuration.
        """
        data = getattr(self._per_thread, "data", None)
        if data is None:
            data = self._per_thread.data = self.model.createData()
        return data

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        del state["_per_thread"]  # a copy or an unpickled robot makes its own workspaces
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._per_thread = threading.local()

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

    @property
    def task_selection(self) -> np.ndarray:
        """The task rows of the frame's world-aligned [v; ω], shape (m, 6).

        The angular rows are scaled by the task's length L: J = task_selection @ J6.
        """
        return self._scaled_selection.copy()

    @property
    def reach(self) -> float:
        """Largest distance [m] of the task frame from the first joint, over 64 configurations."""
        if self._reach is None:
            base = self.base_point()
            rng = np.random.default_rng(2024)
            samples = rng.uniform(self.sample_lower, self.sample_upper, size=(64, self.n))
            self._reach = max(float(np.linalg.norm(self.frame_pose(q)[0] - base))
                              for q in samples)
        return self._reach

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

        Pinocchio's Python binding returns the (6, n, n) tensor with a column-major buffer;
        it is reordered here and checked against finite differences in the tests.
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
            MalformedURDF: A mesh file is missing, not a regular file or cannot be loaded (one
                line; the loader's own lines on stderr are caught into it).
        """
        if self._visual_model is None:
            geom = urdf.build_visual_model(self._full_model, self._urdf_text, self.urdf_path,
                                           self._package_dirs)
            if self._lock_ids:
                _, geoms = pin.buildReducedModel(
                    self._full_model, [geom], self._lock_ids, self._q_reference_full
                )
                geom = geoms[0]
            self._visual_model = geom
        return self._visual_model
