"""The closed-loop simulator: a controller against the URDF's true dynamics.

The plant is Pinocchio's articulated-body algorithm on the true model, integrated with RK4 at
the control period (``plant.substeps`` RK4 steps per period), the torque held between samples.
The controller sees a model with a configurable mass error and noisy measurements; the plant
adds viscous and smooth Coulomb friction, an external torque τ_e and the torque limits. A
non-finite state or torque stops the run: the result keeps everything up to that sample and says
``diverged``.

:func:`build` turns a :class:`~elregion.config.Scenario` into the pieces (robot, singular sets,
regions, trajectory, controller); :func:`simulate` runs them and returns a
:class:`SimulationResult`, which plots, HTML export and the CLI only read.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from elregion.config import (
    RegionParams,
    Scenario,
    TaskSpaceParams,
    per_joint,
    scenario_to_dict,
    validate_scenario,
)
from elregion.controllers import make_controller
from elregion.controllers.base import Controller
from elregion.exceptions import InvalidParameter
from elregion.potentials import TaskRegionShape
from elregion.robot import Robot
from elregion.singularity import (
    SingularityMeasure,
    SingularityReport,
    find_singular_sets,
    make_regions,
)
from elregion.trajectories import (
    JointTrajectory,
    ReferenceSamples,
    make_trajectory,
    sample_reference,
)

__all__ = [
    "Setup",
    "SimulationResult",
    "build",
    "load_result",
    "load_robot",
    "save_result",
    "simulate",
]

DIVERGENCE_SPEED = 1e4  # [rad/s]: a joint faster than this has left physics behind


@dataclass(frozen=True)
class SimulationResult:
    """One closed-loop run (rows = control samples, SI units).

    Attributes:
        robot, controller, preset: Names.
        scenario: The scenario as plain data.
        joint_names: Joint names, in column order.
        task_axes: Task coordinate names.
        t: Sample times [s], shape (k,).
        q, dq: Joint positions [rad] and velocities [rad/s] of the plant, shape (k, n).
        q_d, dq_d: Desired joint positions and velocities.
        x, x_d: Task coordinates and their reference [m], shape (k, m).
        p, p_d: Task-frame position and its reference in the world [m], shape (k, 3).
        tau: Applied (saturated) torque [N·m], shape (k, n).
        tau_cmd: Commanded torque before saturation [N·m], shape (k, n).
        gravity: True gravity torque G(q) [N·m], shape (k, n).
        s: Singularity measure s(q), shape (k,).
        rho: Normalised distance to each region (< 1 inside), shape (k, r).
        coefficients: Tuned β/η of each region (AFRBC), shape (k, r).
        k_p: Tuned k_p, shape (k,).
        k_x: Tuned k_x of each internal task region, shape (k, ri).
        theta_norm: ‖Θ̂‖, shape (k,).
        region_kinds: ``external``/``internal`` of each region; region_names their sets.
        torque_limit: Applied torque limits [N·m], shape (n,).
        position_axes: Unit rows of the task's translation axes in the world, shape (mp, 3).
        orientation_error: Angle of R R_dᵀ [rad] of a pose task, shape (k,); None for a
            position task.
        diverged: Whether the run was stopped by a non-finite or runaway state.
        diverged_at: Time of the divergence [s], or None.
        wall_time: Seconds the run took.
    """

    robot: str
    controller: str
    preset: str
    scenario: dict
    joint_names: tuple[str, ...]
    task_axes: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_d: np.ndarray
    dq_d: np.ndarray
    x: np.ndarray
    x_d: np.ndarray
    p: np.ndarray
    p_d: np.ndarray
    tau: np.ndarray
    tau_cmd: np.ndarray
    gravity: np.ndarray
    s: np.ndarray
    rho: np.ndarray
    coefficients: np.ndarray
    k_p: np.ndarray
    k_x: np.ndarray
    theta_norm: np.ndarray
    region_kinds: tuple[str, ...]
    region_names: tuple[str, ...]
    torque_limit: np.ndarray
    position_axes: np.ndarray
    orientation_error: np.ndarray | None = None
    diverged: bool = False
    diverged_at: float | None = None
    wall_time: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def in_region(self) -> np.ndarray:
        """Whether the arm is inside any singular region at each sample, shape (k,)."""
        if self.rho.shape[1] == 0:
            return np.zeros(len(self.t), dtype=bool)
        return np.any(self.rho < 1.0, axis=1)

    def metrics(self) -> dict:
        """The metrics of :func:`elregion.metrics.compute_metrics`."""
        from elregion.metrics import compute_metrics

        return compute_metrics(self)


@dataclass
class Setup:
    """The pieces of one simulation, built from a scenario by :func:`build`."""

    scenario: Scenario
    preset: str
    robot: Robot
    model: Robot
    report: SingularityReport
    regions: list
    task_regions: list[TaskRegionShape]
    trajectory: JointTrajectory
    controller: Controller
    q0: np.ndarray
    dq0: np.ndarray
    torque_limit: np.ndarray


_REPORT_CACHE: dict[tuple, SingularityReport] = {}


def load_robot(scenario: Scenario) -> Robot:
    """The plant of a scenario (a URDF file or a robot name; default: the exoskeleton)."""
    if scenario.urdf:
        return Robot.from_urdf(scenario.urdf, frame=scenario.frame, task=scenario.task,
                               lock=scenario.lock, length=scenario.length)
    return Robot.from_name(scenario.robot or "exo2dof", frame=scenario.frame, task=scenario.task,
                           lock=scenario.lock, length=scenario.length)


def singular_sets(robot: Robot, scenario: Scenario) -> SingularityReport:
    """The robot's singular sets (cached per robot, task and discovery settings)."""
    sp = scenario.singularities
    key = (str(robot.urdf_path), robot.frame, robot.task.kind, tuple(robot.joint_names),
           robot.task.length, sp.measure, sp.samples, sp.seed)
    if key not in _REPORT_CACHE:
        _REPORT_CACHE[key] = find_singular_sets(robot, measure=sp.measure, samples=sp.samples,
                                                seed=sp.seed)
    return _REPORT_CACHE[key]


def task_regions_of(report: SingularityReport, params: TaskSpaceParams) -> list[TaskRegionShape]:
    """Internal task-space regions (18)–(19) of the internal sets with a compact image."""
    if not params.internal_regions:
        return []
    shapes = []
    for s in report.sets:
        if s.kind == "internal" and s.task_region is not None:
            a = s.task_region.radius + params.internal_margin
            shapes.append(TaskRegionShape(center=s.task_region.center, a=a,
                                          a_r=a + params.transition, Ni=params.Ni))
    return shapes


def build(scenario: Scenario, preset: str = "custom", *, robot: Robot | None = None) -> Setup:
    """Build every piece of a simulation from ``scenario``.

    Raises:
        ElregionError subclasses for a bad robot, trajectory, q0 or parameter.
    """
    # Validated again: a Scenario changed with dataclasses.replace skipped the checks.
    scenario = validate_scenario(scenario)
    robot = robot if robot is not None else load_robot(scenario)
    report = singular_sets(robot, scenario)
    rp: RegionParams = scenario.regions
    # The singular regions (metrics, flags) have radius b; the controller's push may reach a
    # little further (push_margin), so the arm can settle outside a region.
    regions = make_regions(robot, report, b_external=rp.b_external, b_internal=rp.b_internal,
                           normalized=rp.normalized)
    grow = 1.0 + rp.push_margin
    control_regions = regions if rp.push_margin == 0 else make_regions(
        robot, report, b_external=rp.b_external * grow, b_internal=rp.b_internal * grow,
        normalized=rp.normalized)
    task_regions = task_regions_of(report, scenario.task_space)
    trajectory = make_trajectory(robot, scenario.trajectory)
    if scenario.trajectory.kind != "paper51" and scenario.trajectory.center is None:
        # Its swing about q_home, moved to a centre from which all of it keeps clear.
        center = nonsingular_center(robot, regions, swing=trajectory, task_regions=task_regions)
        trajectory = make_trajectory(robot, scenario.trajectory, center=center)
    q_d0, _, _ = trajectory(0.0)
    q0 = robot.check_configuration(q_d0 if scenario.q0 is None else scenario.q0, "q0")
    dq0 = np.zeros(robot.n) if scenario.dq0 is None else np.atleast_1d(
        np.asarray(scenario.dq0, dtype=float))
    if dq0.shape != (robot.n,):
        raise InvalidParameter("dq0", dq0.tolist(), f"{robot.n} values [rad/s]")
    limit = robot.effort if scenario.plant.torque_limit is None else per_joint(
        scenario.plant.torque_limit, robot.n, "plant.torque_limit")
    model = robot.with_mass_scale(1.0 + scenario.mass_error) if scenario.mass_error else robot
    if model is robot:
        model = robot.with_mass_scale(1.0)  # its own Pinocchio data: never shares the plant's
    lo, hi = trajectory.span()
    q_range = np.stack([np.maximum(lo - 0.3, robot.sample_lower),
                        np.minimum(hi + 0.3, robot.sample_upper)], axis=1)
    q_range[:, 1] = np.maximum(q_range[:, 1], q_range[:, 0] + 1e-3)
    controller = make_controller(scenario.controller, scenario, model, control_regions,
                                 task_regions, q_range=q_range, torque_limit=limit)
    return Setup(scenario, preset, robot, model, report, regions, task_regions, trajectory,
                 controller, q0, dq0, limit)


def nonsingular_center(robot: Robot, regions: list, clearance: float = 1.5,
                       swing: JointTrajectory | None = None,
                       task_regions: list[TaskRegionShape] | None = None) -> np.ndarray:
    """A configuration near ``robot.q_home`` at least ``clearance`` region radii from every set.

    The default trajectory of a robot given by its URDF alone swings around it, so that the
    run starts outside the singular regions (a UR5's zero posture is singular twice over).
    With ``swing``, the trajectory to be moved there, the whole swing (its offsets from its
    centre, sampled over the slowest joint's period) must keep the clearance, not only the
    centre; and its tool must keep out of every internal task region (distance / a_r counts as
    ρ there).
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

    def clear(q: np.ndarray, floor: float = -np.inf) -> float:
        """The swing's smallest clearance; once it is at or below ``floor``, that is enough."""
        worst = np.inf
        for p in q + offsets:
            worst = min(worst, min((r.rho(p) for r in regions), default=np.inf))
            if shapes:
                x = S @ robot.frame_pose(p)[0]
                worst = min(worst, min(float(np.linalg.norm(x - t.center)) / t.a_r
                                       for t in shapes))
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
    return best


def simulate(setup: Setup, *, progress: Callable[[int, int], None] | None = None
             ) -> SimulationResult:
    """Run the closed loop of ``setup``.

    Args:
        setup: From :func:`build`.
        progress: Called as ``progress(k, total)`` every 100 samples.

    Returns:
        The result, up to the divergence if the run diverged.
    """
    sc = setup.scenario
    robot, controller = setup.robot, setup.controller
    n, dt = robot.n, sc.dt
    steps = int(round(sc.duration / dt))
    t = np.arange(steps + 1) * dt
    ref: ReferenceSamples = sample_reference(robot, setup.trajectory, t)
    plant = sc.plant
    viscous = per_joint(plant.viscous, n, "plant.viscous")
    coulomb = per_joint(plant.coulomb, n, "plant.coulomb")
    tau_ext = per_joint(plant.tau_ext, n, "plant.tau_ext")
    window = plant.tau_ext_window
    v_c = plant.coulomb_speed
    limit = setup.torque_limit
    rng = np.random.default_rng(sc.seed)
    noise_q = rng.normal(scale=plant.noise_q, size=(steps + 1, n)) if plant.noise_q else None
    noise_dq = rng.normal(scale=plant.noise_dq, size=(steps + 1, n)) if plant.noise_dq else None
    measure = SingularityMeasure(robot, setup.report.measure)
    regions = setup.regions
    nr, nti = len(regions), len(setup.task_regions)
    m = robot.task.dim

    log_q = np.full((steps + 1, n), np.nan)
    log_dq = np.full((steps + 1, n), np.nan)
    log_x = np.full((steps + 1, m), np.nan)
    log_p = np.full((steps + 1, 3), np.nan)
    log_tau = np.full((steps + 1, n), np.nan)
    log_cmd = np.full((steps + 1, n), np.nan)
    log_g = np.full((steps + 1, n), np.nan)
    log_s = np.full(steps + 1, np.nan)
    pose = robot.task.kind == "pose"
    log_rot = np.full(steps + 1, np.nan) if pose else None
    log_rho = np.full((steps + 1, nr), np.nan)
    log_coef = np.full((steps + 1, nr), np.nan)
    log_kp = np.full(steps + 1, np.nan)
    log_kx = np.full((steps + 1, nti), np.nan)
    log_theta = np.full(steps + 1, np.nan)

    has_friction = bool(np.any(viscous) or np.any(coulomb))
    neg_limit = -limit

    def accel(q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        if has_friction:
            tau = tau - viscous * v - coulomb * np.tanh(v / v_c)
        return robot.forward_dynamics(q, v, tau)

    q, v = setup.q0.copy(), setup.dq0.copy()
    controller.reset()
    diverged, diverged_at = False, None
    last = steps
    h = dt / plant.substeps
    start = time.perf_counter()
    for k in range(steps + 1):
        tk = t[k]
        qm = q if noise_q is None else q + noise_q[k]
        vm = v if noise_dq is None else v + noise_dq[k]
        out = controller.compute(tk, qm, vm, ref.at(k))
        tau = np.maximum(np.minimum(out.tau, limit), neg_limit)
        # Log the plant's own state (what really happened), with what the controller decided.
        # One kinematics pass gives the pose, the task coordinates and J for s(q).
        kin = robot.update(q, v, dynamics=False, jacobian_dot=False)
        log_q[k], log_dq[k], log_p[k], log_x[k] = q, v, kin.p, kin.x
        log_tau[k], log_cmd[k] = tau, out.tau_raw
        log_g[k] = robot.gravity(q)
        log_s[k] = measure.of_jacobian(kin.J)
        if log_rot is not None:
            log_rot[k] = robot.orientation_error(kin.R, ref.R_d[k])
        for i, region in enumerate(regions):
            log_rho[k, i] = region.rho(q)
        lg = out.log or {}
        if "coefficients" in lg and nr:
            log_coef[k] = lg["coefficients"]
        if "k_p" in lg:
            log_kp[k] = lg["k_p"]
        if "k_x" in lg and nti:
            log_kx[k] = lg["k_x"]
        if "theta_norm" in lg:
            log_theta[k] = lg["theta_norm"]
        # A sum is finite only if every term is: one check for torque and state.
        if not math.isfinite(float(out.tau_raw.sum() + q.sum() + v.sum())):
            diverged, diverged_at, last = True, float(tk), k
            break
        if progress is not None and k % 100 == 0:
            progress(k, steps)
        if k == steps:
            break
        applied = tau + (tau_ext if window is None or window[0] <= tk < window[1] else 0.0)
        for _ in range(plant.substeps):
            q, v = _rk4(accel, q, v, applied, h)
        controller.integrate(out.theta_rate, dt)
        speed = float(np.abs(v).max())
        if not (math.isfinite(speed) and math.isfinite(float(q.sum()))) or speed > \
                DIVERGENCE_SPEED:
            diverged, diverged_at, last = True, float(t[k + 1]), k
            break
    wall = time.perf_counter() - start
    if progress is not None:
        progress(steps if not diverged else last, steps)
    keep = slice(0, last + 1)
    return SimulationResult(
        robot=robot.name,
        controller=controller.name,
        preset=setup.preset,
        scenario=scenario_to_dict(sc),
        joint_names=tuple(robot.joint_names),
        task_axes=robot.task.axes,
        t=t[keep],
        q=log_q[keep],
        dq=log_dq[keep],
        q_d=ref.q_d[keep],
        dq_d=ref.dq_d[keep],
        x=log_x[keep],
        x_d=ref.x_d[keep],
        p=log_p[keep],
        p_d=ref.p_d[keep],
        tau=log_tau[keep],
        tau_cmd=log_cmd[keep],
        gravity=log_g[keep],
        s=log_s[keep],
        rho=log_rho[keep],
        coefficients=log_coef[keep],
        k_p=log_kp[keep],
        k_x=log_kx[keep],
        theta_norm=log_theta[keep],
        region_kinds=tuple(r.kind for r in regions),
        region_names=tuple(r.describe() for r in regions),
        torque_limit=limit.copy(),
        position_axes=robot.task.position_axes.copy(),
        orientation_error=None if log_rot is None else log_rot[keep],
        diverged=diverged,
        diverged_at=diverged_at,
        wall_time=wall,
    )


def _rk4(accel, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float
         ) -> tuple[np.ndarray, np.ndarray]:
    a1 = accel(q, v, tau)
    q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
    a2 = accel(q2, v2, tau)
    q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
    a3 = accel(q3, v3, tau)
    q4, v4 = q + h * v3, v + h * a3
    a4 = accel(q4, v4, tau)
    q_new = q + (h / 6.0) * (v + 2 * v2 + 2 * v3 + v4)
    v_new = v + (h / 6.0) * (a1 + 2 * a2 + 2 * a3 + a4)
    return q_new, v_new


# ----------------------------------------------------------------------------- saved runs
_ARRAYS = ("t", "q", "dq", "q_d", "dq_d", "x", "x_d", "p", "p_d", "tau", "tau_cmd", "gravity",
           "s", "rho", "coefficients", "k_p", "k_x", "theta_norm", "torque_limit",
           "position_axes")


def save_result(result: SimulationResult, path) -> None:
    """Save a run as NPZ (written atomically).

    Arrays ``t``, ``q``, ``dq``, ``q_d``, ``x``, ``x_d``, ``tau`` (rows = samples, SI units) and
    the rest of :class:`SimulationResult`; ``meta`` holds the names, flags and the scenario as
    JSON text. :func:`load_result` reads it back.
    """
    import json

    from elregion.io import atomic_path

    meta = {
        "robot": result.robot, "controller": result.controller, "preset": result.preset,
        "scenario": result.scenario, "joint_names": list(result.joint_names),
        "task_axes": list(result.task_axes), "region_kinds": list(result.region_kinds),
        "region_names": list(result.region_names), "diverged": result.diverged,
        "diverged_at": result.diverged_at, "wall_time": result.wall_time,
    }
    arrays = {name: getattr(result, name) for name in _ARRAYS}
    if result.orientation_error is not None:
        arrays["orientation_error"] = result.orientation_error
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, meta=np.array(json.dumps(meta)), **arrays)


def load_result(path) -> SimulationResult:
    """Read a run saved by :func:`save_result`.

    Raises:
        ConfigError: The file is missing or is not an elregion run.
    """
    import json
    import zipfile

    from elregion.exceptions import ConfigError

    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            arrays = {name: data[name] for name in _ARRAYS}
            if "orientation_error" in data:  # pose tasks only
                arrays["orientation_error"] = data["orientation_error"]
    except FileNotFoundError:
        raise ConfigError(f"run file not found: {path}") from None
    except (KeyError, ValueError, OSError, zipfile.BadZipFile) as e:
        raise ConfigError(f"{path} is not an elregion run (NPZ from `elregion simulate --out`):"
                          f" {e}") from None
    return SimulationResult(
        robot=meta["robot"], controller=meta["controller"], preset=meta["preset"],
        scenario=meta["scenario"], joint_names=tuple(meta["joint_names"]),
        task_axes=tuple(meta["task_axes"]), region_kinds=tuple(meta["region_kinds"]),
        region_names=tuple(meta["region_names"]), diverged=meta["diverged"],
        diverged_at=meta["diverged_at"], wall_time=meta["wall_time"], **arrays,
    )
