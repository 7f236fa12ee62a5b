"""From a scenario to the pieces of a run: robot, singular sets, regions, trajectory, controller.

:func:`build` checks every input right after the robot loads — q0, dq0, the trajectory, every
per-joint vector of every section, torque limits — before the singular sets are searched (the
slow part), so bad input is refused at once. The singular sets come from a report the caller
already has (``report=``), or from one cache, :class:`~elregion.singular.cache.DiscoveryCache`:
in memory, then on disk (:mod:`elregion.singular.cache`). :func:`build` uses the process's
own (:func:`~elregion.singular.cache.default_cache`) unless it is given one; with
``ELREGION_CACHE=off`` that one keeps nothing and every build searches.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from elregion.controllers.base import Controller
from elregion.exceptions import InvalidParameter
from elregion.plants import Plant, check_plant_params, make_plant
from elregion.regions import (
    Region,
    TaskSpaceRegion,
    joint_limit_regions,
    limit_bands,
    make_regions,
    task_regions_of,
)
from elregion.robot import Robot
from elregion.scenario.config import Scenario, _sections, scenario_label, validate_scenario
from elregion.scenario.params import field_meta, per_joint
from elregion.scenario.registry import ControllerContext, controller_spec
from elregion.singular.cache import DiscoveryCache, default_cache
from elregion.singular.discovery import check_report
from elregion.singular.measure import SingularityReport
from elregion.trajectories import (
    TASK_KINDS,
    IKSettings,
    JointTrajectory,
    TaskPath,
    Trajectory,
    check_trajectory,
    fit_to_limits,
    make_task_path,
    make_trajectory,
    solve_path,
)

__all__ = ["DiscoveryCache", "Setup", "build", "check_inputs", "load_robot",
           "nonsingular_center", "task_trajectory", "with_payload"]


@dataclass(frozen=True)
class Setup:
    """The pieces of one simulation, built from a scenario by :func:`build`.

    Attributes:
        scenario: The validated scenario.
        preset: Name of its preset (a label).
        robot: The plant's robot (the true model, with ``plant.armature`` and
            ``plant.payload`` if any).
        model: The controller's model (mass error applied; its own Pinocchio data).
        report: The singular sets.
        regions: The singular regions (radius b): metrics, plots and the HTML use them.
        control_regions: The regions the controller pushes from: radius (1 + push_margin)·b.
        task_regions: Internal task-space regions (18)–(19) of the internal sets (the
            reference keeps clear of them; AFRBC pulls from those of the sets it may not pass
            through, regions.pass_through).
        trajectory: The desired trajectory (:class:`elregion.Trajectory`), the one the
            controller tracks: there is one place for it. A setup made with another trajectory
            (``dataclasses.replace(setup, trajectory=t)``) or another controller gets a copy
            of the controller with the setup's trajectory set; :func:`simulate` runs the
            controller's (set later with ``setup.controller.set_trajectory``, that one).
        controller: The controller, trajectory set.
        q0: Initial joint positions [rad], shape (n,).
        dq0: Initial joint velocities [rad/s], shape (n,).
        torque_limit: Applied torque limits [N·m], shape (n,).
        plant: What :func:`elregion.simulation.loop.simulate` steps (:mod:`elregion.plants`),
            built from ``robot`` and ``scenario.plant`` (None: simulate builds it).
    """

    scenario: Scenario
    preset: str
    robot: Robot
    model: Robot
    report: SingularityReport
    regions: list[Region]
    control_regions: list[Region]
    task_regions: list[TaskSpaceRegion]
    trajectory: Trajectory
    controller: Controller
    q0: np.ndarray
    dq0: np.ndarray
    torque_limit: np.ndarray
    plant: Plant | None = None

    def __post_init__(self) -> None:
        if self.controller.trajectory is not self.trajectory:
            import copy

            controller = copy.copy(self.controller)  # the original keeps its own
            controller.set_trajectory(self.trajectory)
            object.__setattr__(self, "controller", controller)


def discover(robot: Robot, scenario: Scenario, *, disk: bool = True) -> SingularityReport:
    """The singular sets of ``robot`` with the scenario's discovery settings.

    Read from the disk cache of :mod:`elregion.singular.cache` when an earlier run searched the
    same kinematics with the same settings (``disk=False``, or ``ELREGION_CACHE=off``: search).
    Nothing is kept in memory: a :class:`DiscoveryCache` does that.
    """
    return DiscoveryCache(memory=False, disk=disk).report(robot, scenario)


def load_robot(scenario: Scenario) -> Robot:
    """The plant of a scenario (a URDF file or a robot name; default: the exoskeleton)."""
    if scenario.urdf:
        return Robot.from_urdf(scenario.urdf, frame=scenario.frame, task=scenario.task,
                               lock=scenario.lock, length=scenario.length)
    return Robot.from_name(scenario.robot or "exo2dof", frame=scenario.frame, task=scenario.task,
                           lock=scenario.lock, length=scenario.length)


@dataclass(frozen=True)
class _Inputs:
    q0: np.ndarray | None
    dq0: np.ndarray
    torque_limit: np.ndarray


MAX_LOG_BYTES = 2 * 1024**3  # what the kept arrays of one run may take (log_every set)


def check_inputs(robot: Robot, scenario: Scenario) -> _Inputs:
    """Check everything about ``scenario`` that depends on the robot, before any search.

    Every ``vector`` field of every section (K2, Γ, friction, the trajectory's centre and
    amplitudes, ...) has one value or one per joint; q0 and dq0 have one per joint, q0 within
    the joint limits; the trajectory can be built; the controller's task is trackable (m ≤ n).

    Raises:
        InvalidParameter: A value that does not fit the robot (the message names it).
    """
    robot.require_task_rank()
    n, m = robot.n, robot.task.dim
    samples = int(round(scenario.duration / scenario.dt)) + 1
    # The logs keep one sample in log_every (null: as many as fit in 256 MiB).
    kept = samples if scenario.log_every is None else (samples - 1) // scenario.log_every + 2
    log_bytes = kept * (13 * n + 2 * m + 24) * 8  # states, torques, references, channels
    if scenario.log_every is not None and log_bytes > MAX_LOG_BYTES:
        raise InvalidParameter("log_every", scenario.log_every,
                               f"logs that fit in {MAX_LOG_BYTES / 1024**3:g} GiB: {kept} kept "
                               f"samples of a {n}-joint robot need about "
                               f"{log_bytes / 1024**3:.3g} GiB (raise log_every, or leave it "
                               "null to keep as many as fit in 256 MiB)")
    spec = controller_spec(scenario.controller)
    if spec.param_section is not None:
        spec.check_params(scenario.section(spec.param_section), robot)
    for name, section in [*(("", scenario),),
                          *((k, getattr(scenario, k)) for k in _sections())]:
        cls = type(section)
        for f in fields(cls):
            meta = field_meta(f)
            if meta["kind"] != "vector" or f.name in ("q0", "dq0"):
                continue
            value = getattr(section, f.name)
            if value is not None:
                per_joint(value, n, f"{name}.{f.name}" if name else f.name)
    q0 = None if scenario.q0 is None else robot.check_configuration(scenario.q0, "q0")
    dq0 = np.zeros(n) if scenario.dq0 is None else np.atleast_1d(
        np.asarray(scenario.dq0, dtype=float))
    if dq0.shape != (n,):
        raise InvalidParameter("dq0", dq0.tolist(), f"{n} values [rad/s], one per joint "
                               f"{robot.joint_names}")
    if scenario.trajectory.kind in TASK_KINDS:  # read (a waypoint file) and checked at once
        make_task_path(robot, scenario.trajectory, scenario.duration)
    else:
        trajectory = make_trajectory(robot, scenario.trajectory, center=robot.q_home)
        if scenario.trajectory.kind == "paper51" or scenario.trajectory.center is not None:
            check_within_limits(robot, trajectory)  # a default one is fitted inside them
    check_plant_params(scenario.plant)
    limit = robot.effort if scenario.plant.torque_limit is None else per_joint(
        scenario.plant.torque_limit, n, "plant.torque_limit")
    return _Inputs(q0, dq0, limit)


def build(scenario: Scenario, preset: str | None = None, *, robot: Robot | None = None,
          cache: DiscoveryCache | None = None, report: SingularityReport | None = None,
          trajectory: Trajectory | TaskPath | None = None) -> Setup:
    """Build every piece of a simulation from ``scenario``.

    Args:
        scenario: The scenario (validated again here: ``dataclasses.replace`` checks nothing).
        preset: A label for the result (None: the preset the scenario was loaded with,
            :func:`elregion.load_scenario`, kept through ``apply_overrides``; else
            ``custom``).
        robot: The plant's robot, if already loaded (it must match the scenario).
        cache: Where singular sets already found are kept (None: the process's own,
            :func:`~elregion.singular.cache.default_cache`: memory, then the disk cache).
        report: The robot's singular sets, if already found (``elregion.find_singular_sets``):
            used as they are, after a check that they are this robot's
            (:func:`elregion.singular.discovery.check_report`), so nothing is searched.
        trajectory: The trajectory to track instead of the scenario's: an
            :class:`elregion.Trajectory`, or a task-space path (:class:`elregion.TaskPath`),
            solved like the scenario's (:func:`task_trajectory`).

    Raises:
        ElregionError: A subclass of it for a bad robot, trajectory, q0, parameter or
            ``report``.
    """
    if preset is None:
        preset = scenario_label(scenario)
    scenario = validate_scenario(scenario)
    robot = robot if robot is not None else load_robot(scenario)
    inputs = check_inputs(robot, scenario)
    # The plant before the search too: a missing MuJoCo or a bad MJCF is refused at once.
    armature = per_joint(scenario.plant.armature, robot.n, "plant.armature")
    plant_robot = robot
    if np.any(armature > 0):
        plant_robot = robot.with_mass_scale(1.0)  # a copy of the true model, its own data
        plant_robot.model.armature = armature  # its workspaces are made from it when first used
    if scenario.plant.payload > 0:
        plant_robot = with_payload(plant_robot, scenario.plant.payload)
    plant = make_plant(plant_robot, scenario.plant, dt=scenario.dt,
                       torque_limit=inputs.torque_limit)
    spec = controller_spec(scenario.controller)
    if report is not None:
        # Its own measure: the regions of its coupled sets are drawn on it.
        check_report(robot, report, measure=getattr(report, "measure", None))
    else:
        report = (cache if cache is not None else default_cache()).report(robot, scenario)
    rp = scenario.regions
    regions = make_regions(robot, report, b_external=rp.b_external, b_internal=rp.b_internal,
                           normalized=rp.normalized)
    # The singular regions (metrics, flags) have radius b; the controller's push may reach a
    # little further (push_margin), so the arm can settle outside a region.
    grow = 1.0 + rp.push_margin
    control_regions = regions if rp.push_margin == 0 else [
        r.with_radius(r.radius * grow) for r in regions]
    tsp = scenario.task_space
    task_regions = task_regions_of(report, margin=tsp.internal_margin,
                                   transition=tsp.transition, Ni=tsp.Ni) \
        if tsp.internal_regions else []
    if rp.joint_limits:
        # The joints' stops, pushed from like singular sets (each band its own width).
        control_regions = [*control_regions, *joint_limit_regions(robot, rp.limit_band)]
    if trajectory is not None and not isinstance(trajectory, TaskPath):
        trajectory = check_trajectory(trajectory, robot)
    elif trajectory is not None or scenario.trajectory.kind in TASK_KINDS:
        trajectory = task_trajectory(robot, scenario, regions, task_regions, inputs.q0,
                                     path=trajectory)
    else:
        trajectory = _joint_trajectory(robot, scenario, regions, task_regions)
    q_d0, _, _ = trajectory.joint(0.0)
    q0 = inputs.q0 if inputs.q0 is not None else robot.check_configuration(q_d0, "q0")
    # The controller's model has its own Pinocchio data: it never shares the plant's, and it
    # knows nothing of the plant's armature or payload.
    model = robot.with_mass_scale(1.0 + scenario.mass_error)
    lo, hi = trajectory.span(scenario.duration)
    q_range = np.stack([np.maximum(lo - 0.3, robot.sample_lower),
                        np.minimum(hi + 0.3, robot.sample_upper)], axis=1)
    q_range[:, 1] = np.maximum(q_range[:, 1], q_range[:, 0] + 1e-3)
    section = spec.param_section
    params = scenario.section(section) if section is not None else None
    context = ControllerContext(name=spec.name, params=params, scenario=scenario, model=model,
                                regions=tuple(control_regions),
                                task_regions=tuple(task_regions), q_range=q_range,
                                torque_limit=inputs.torque_limit)
    controller = spec.build(context)
    controller.set_safety(scenario.safety, scenario.dt)  # the hardware call's (step)
    controller.set_trajectory(trajectory)
    return Setup(scenario, preset, plant_robot, model, report, regions, control_regions,
                 task_regions, trajectory, controller, q0, inputs.dq0, inputs.torque_limit,
                 plant)


def _joint_trajectory(robot: Robot, scenario: Scenario, regions: list[Region],
                      task_regions: list[TaskSpaceRegion]) -> JointTrajectory:
    """The scenario's joint-space trajectory; a default one moved clear of the regions."""
    trajectory = make_trajectory(robot, scenario.trajectory)
    if scenario.trajectory.kind != "paper51" and scenario.trajectory.center is None:
        # Its swing about q_home, moved to a centre from which all of it keeps clear, and
        # fitted inside the joint range, clear of the limit bands.
        center = nonsingular_center(robot, regions, swing=trajectory, task_regions=task_regions)
        trajectory = fit_to_limits(make_trajectory(robot, scenario.trajectory, center=center),
                                   robot.lower, robot.upper,
                                   LIMIT_CLEARANCE * limit_bands(robot,
                                                                 scenario.regions.limit_band))
    return trajectory


def task_trajectory(robot: Robot, scenario: Scenario, regions: list[Region],
                    task_regions: list[TaskSpaceRegion], q0: np.ndarray | None, *,
                    path: TaskPath | None = None) -> Trajectory:
    """The joint reference of the scenario's task-space path (or of ``path``).

    Solved on the plant's robot, before any controller exists, so that every controller of a
    comparison tracks the same reference (:mod:`elregion.trajectories.task`), from ``q0`` —
    or, without one, from a posture near home clear of every singular region (the path's
    defaults, a circle through the tool's start position, start there); on a grid of
    ``trajectory.ik_dt`` (the run's dt by default: a knot at every control sample).
    """
    tp = scenario.trajectory
    if path is None:
        path = make_task_path(robot, tp, scenario.duration)
    q_start = q0 if q0 is not None else nonsingular_center(robot, regions,
                                                          task_regions=task_regions)
    settings = IKSettings(damping=tp.ik_damping, band=tp.ik_band)
    return solve_path(robot, path, q_start, dt=tp.ik_dt or scenario.dt, settings=settings,
                      horizon=scenario.duration)


def with_payload(robot: Robot, mass: float) -> Robot:
    """A copy of ``robot`` carrying a point mass at its task frame's origin.

    The mass is added to the inertia of the frame's parent joint (its body in Pinocchio's
    model), at the frame's placement in that joint's frame, with no rotational inertia of its
    own: the gravity torque grows by −m J_p(q)ᵀ g and M(q) by m J_pᵀJ_p. The MuJoCo plant adds
    the same mass at the same point of the model it builds from the URDF
    (:mod:`elregion.plants.mujoco_plant`). Only the plant gets it: the controller's model is
    made from the robot as loaded.

    Args:
        robot: The plant's robot.
        mass: The payload [kg], ≥ 0.
    """
    import pinocchio as pin

    other = robot.with_mass_scale(1.0)  # a copy with its own model (and workspaces, made when used)
    frame = other.model.frames[other.frame_id]
    joint = int(frame.parentJoint)
    point = pin.Inertia(float(mass), np.asarray(frame.placement.translation, dtype=float),
                        np.zeros((3, 3)))
    other.model.inertias[joint] = other.model.inertias[joint] + point
    return other


LIMIT_CLEARANCE = 1.2
"""The default trajectory keeps this many limit bands (``regions.limit_band``) from a stop."""


def check_within_limits(robot: Robot, trajectory: Trajectory) -> None:
    """Refuse a trajectory that asks a joint to go beyond its limits (:class:`InvalidParameter`)."""
    lo, hi = trajectory.span()
    tol = 1e-9
    bad = np.flatnonzero((lo < robot.lower - tol) | (hi > robot.upper + tol))
    if len(bad):
        j = int(bad[0])
        raise InvalidParameter(
            "trajectory", f"{robot.joint_names[j]} over [{lo[j]:.4g}, {hi[j]:.4g}]",
            f"a swing within the joint's limits [{robot.lower[j]:.4g}, {robot.upper[j]:.4g}] "
            "(or no trajectory.center, for one fitted inside them)")


GRAVITY_SHARE = 0.8
"""The default trajectory's swing holds the arm with at most this share of each effort limit."""


def nonsingular_center(robot: Robot, regions: list[Region], clearance: float = 1.5,
                       swing: JointTrajectory | None = None,
                       task_regions: list[TaskSpaceRegion] | None = None,
                       gravity_share: float | None = GRAVITY_SHARE) -> np.ndarray:
    """A configuration near ``robot.q_home`` at least ``clearance`` region radii from every set.

    The default trajectory of a robot given by its URDF alone swings around it, so that the
    run starts outside the singular regions (a UR5's zero posture is singular twice over).
    With ``swing``, the trajectory to be moved there, the whole swing (its offsets from its
    centre, sampled over the slowest joint's period) must keep the clearance, not only the
    centre; and its tool must keep out of every internal task region (distance / a_r counts as
    ρ there). With ``gravity_share``, a centre whose swing needs more than that share of some
    joint's effort limit just to hold the arm against gravity is not taken while one that needs
    less is found (Baxter's stretched zero posture needs 56 N·m of a 50 N·m drive: its real arm
    carries springs its URDF does not model).
    """
    q_home = robot.q_home
    lo = np.minimum(robot.sample_lower + 0.1, q_home)
    hi = np.maximum(robot.sample_upper - 0.1, q_home)
    offsets = np.zeros((1, robot.n))
    if swing is not None:
        omega = swing.omega[(swing.omega > 0) & (swing.amplitude != 0)]
        t = np.zeros(1)  # nothing moves: it holds at centre + a·sin(φ)
        if omega.size:
            # Over the slowest joint's period, at least 24 samples per period of the fastest.
            count = int(min(24 * np.ceil(omega.max() / omega.min()), 240))
            t = np.linspace(0.0, 2 * np.pi / float(omega.min()), count, endpoint=False)
        offsets = swing(t)[0].reshape(-1, robot.n) - swing.center

    S = robot.task.position_axes
    shapes = list(task_regions or [])

    limit = np.where(np.isfinite(robot.effort) & (robot.effort > 0), robot.effort, np.inf)
    share = np.inf if gravity_share is None else float(gravity_share)
    weigh = gravity_share is not None and bool(np.any(np.isfinite(limit)))

    def clear(q: np.ndarray, floor: float = -np.inf) -> float:
        """The swing's smallest clearance; once it is at or below ``floor``, that is enough.

        A swing that cannot be held within ``gravity_share`` of the limits scores −inf.
        """
        worst = np.inf
        if weigh and any(float(np.max(np.abs(robot.gravity(p)) / limit)) > share
                         for p in q + offsets):
            return -np.inf
        for p in q + offsets:
            worst = min(worst, min((r.rho(p) for r in regions), default=np.inf))
            if shapes:
                x = S @ robot.frame_pose(p)[0]
                worst = min(worst, min(t.rho(x) for t in shapes))
            if worst <= floor:
                break
        return worst

    if clear(q_home) >= clearance:
        return q_home.copy()
    rng = np.random.default_rng(0)
    best, best_clear = q_home.copy(), clear(q_home)
    for radius in np.linspace(0.1, 1.5, 15):
        candidates = np.clip(q_home + rng.uniform(-radius, radius, size=(64, robot.n)), lo, hi)
        # A candidate that cannot beat the best so far need not be scored to the end.
        scores = np.array([clear(c, floor=min(best_clear, clearance)) for c in candidates])
        ok = np.flatnonzero(scores >= clearance)
        if len(ok):
            dist = np.linalg.norm(candidates[ok] - q_home, axis=1)
            return candidates[ok[int(np.argmin(dist))]]
        k = int(np.argmax(scores))
        if scores[k] > best_clear:
            best, best_clear = candidates[k], scores[k]
    if weigh and best_clear == -np.inf:  # nowhere near home can it be held: as before
        return nonsingular_center(robot, regions, clearance, swing, task_regions, None)
    return best

