"""The closed-loop simulator: a controller against the URDF's true dynamics.

The plant (:mod:`elregion.plants`: Pinocchio's articulated-body algorithm or MuJoCo, on the
true model) is stepped one control period at a time, the torque held between samples; it adds
viscous and smooth Coulomb friction, an external torque τ_e and the hard joint stops, and
reports how far past its limits each joint went. The controller sees a model with a
configurable mass error and noisy, possibly delayed measurements; the simulator saturates its
torque at the limits. A non-finite state or torque stops the run: the result keeps everything
up to that sample and says ``diverged``.

:func:`simulate` runs the pieces :func:`elregion.simulation.build.build` made and returns a frozen
:class:`SimulationResult`, which plots, HTML export and the CLI only read. The simulator knows
no controller: it calls ``compute`` and ``advance`` (:mod:`elregion.controllers.base`) and
records the channels the controller declares.

The loop is the compiled core's (``src/core/loop.cpp``, :mod:`elregion.core`), one loop for
every controller and every plant: a built-in law and the Pinocchio plant run there as they are,
a controller or plant written in Python through their trampolines
(:meth:`~elregion.controllers.base.Controller.core_controller`,
:meth:`~elregion.plants.base.Plant.core_engine`). Each run works on its own copies of the
controller's state and of every workspace, so one setup may be simulated from several threads
at once and each gets the result it would get alone (a plant written in Python, which keeps
one state, is run by one thread at a time).
"""

from __future__ import annotations

import math
import threading
import time
import weakref
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from elregion.controllers.base import Channel
from elregion.plants import PinocchioPlant, Plant, make_plant
from elregion.plants.base import RUNAWAY_SPEED
from elregion.plants.base import rk4 as _rk4  # noqa: F401  (its old home, for callers of _rk4)
from elregion.scenario.config import scenario_to_dict
from elregion.simulation.build import Setup
from elregion.simulation.chunks import CHUNK_SAMPLES, Streamed, run_chunks, thinning
from elregion.singular.measure import SingularityMeasure

__all__ = ["DIVERGENCE_SPEED", "LOG_BUDGET_BYTES", "SimulationResult", "log_every", "loop_inputs",
           "simulate"]

DIVERGENCE_SPEED = RUNAWAY_SPEED  # [rad/s]: a joint faster than this has left physics behind
LOG_BUDGET_BYTES = 256 * 2**20
"""With ``log_every`` null, a run keeps every sample in its logs while they hold at most this
much (estimated as :func:`run_bytes` does), else one sample in the fewest that fit [bytes]: a
run at the sample limit holds its chunk and 256 MiB of logs."""


@dataclass(frozen=True)
class SimulationResult:
    """One closed-loop run (rows = control samples, SI units).

    Attributes:
        robot: Name of the robot.
        controller: Name of the controller.
        preset: Name of the preset the scenario was loaded with.
        scenario: The scenario as plain data.
        joint_names: Joint names, in column order.
        task_axes: Task coordinate names.
        t: Sample times [s], shape (k,).
        q: Joint positions of the plant [rad], shape (k, n).
        dq: Joint velocities of the plant [rad/s], shape (k, n).
        q_d: Desired joint positions [rad], shape (k, n).
        dq_d: Desired joint velocities [rad/s], shape (k, n).
        x: Task coordinates [m], shape (k, m).
        x_d: Their reference [m], shape (k, m).
        p: Task-frame position in the world [m], shape (k, 3).
        p_d: Its reference [m], shape (k, 3).
        tau: Applied (saturated) torque [N·m], shape (k, n).
        tau_cmd: Commanded torque before saturation [N·m], shape (k, n).
        gravity: True gravity torque G(q) [N·m], shape (k, n).
        s: Singularity measure s(q), shape (k,).
        rho: Normalised distance to each singular region (< 1 inside), shape (k, r).
        region_kinds: ``external``/``internal`` of each region.
        region_names: What each region surrounds.
        torque_limit: Applied torque limits [N·m], shape (n,).
        position_axes: Unit rows of the task's translation axes in the world, shape (mp, 3).
        channels: What the controller logged: name → array of shape (k, *channel shape), NaN
            where it logged nothing.
        channel_info: name → :class:`~elregion.controllers.base.Channel` (shape, unit, doc).
        region_radii: Joint-space radius b of each region [rad], shape (r,).
        region_bands: For a planar task, the smallest and largest tool distance from
            ``base_point`` inside each region [m], shape (r, 2) (NaN where not drawn).
        push_bands: The same for the controller's push regions ((1 + push_margin)·b).
        base_point: World position of the first joint [m], shape (3,).
        orientation_error: Angle of R R_dᵀ [rad] of a pose task, shape (k,); None for a
            position task.
        diverged: Whether the run was stopped by a non-finite or runaway state.
        diverged_at: Time of the divergence [s], or None.
        wall_time: Seconds the run took.
        period: Period of the reference [s] (the slowest joint's), None if it holds still.
        joint_limit_excess: How far past its limits each joint of the plant went during the
            period that ends at each sample, before a hard stop acted (row 0: q0's) [rad or m],
            shape (k, n) (:mod:`elregion.plants`); None for a run saved without it.
        engine: The plant's engine (``pinocchio`` or ``mujoco``).
        log_every: The arrays keep the samples k with k % log_every == 0, and the last
            (``log_every`` of the scenario: 1 keeps them all).
        full_rate_metrics: With log_every > 1, the metrics of every sample, taken as the run
            ran (what :meth:`metrics` returns: the thinned arrays cannot give them); None
            when the arrays hold every sample.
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
    region_kinds: tuple[str, ...]
    region_names: tuple[str, ...]
    torque_limit: np.ndarray
    position_axes: np.ndarray
    channels: Mapping[str, np.ndarray] = field(default_factory=dict)
    channel_info: Mapping[str, Channel] = field(default_factory=dict)
    region_radii: np.ndarray = field(default_factory=lambda: np.zeros(0))
    region_bands: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    push_bands: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    base_point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    orientation_error: np.ndarray | None = None
    diverged: bool = False
    diverged_at: float | None = None
    wall_time: float = 0.0
    period: float | None = None
    joint_limit_excess: np.ndarray | None = None
    engine: str = "pinocchio"
    log_every: int = 1
    full_rate_metrics: Mapping[str, Any] | None = None

    @property
    def dt(self) -> float:
        """Spacing of the logged samples [s]: the control period, times :attr:`log_every`."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def in_region(self) -> np.ndarray:
        """Whether the arm is inside any singular region at each sample, shape (k,)."""
        if self.rho.shape[1] == 0:
            return np.zeros(len(self.t), dtype=bool)
        return np.any(self.rho < 1.0, axis=1)

    def channel(self, name: str) -> np.ndarray | None:
        """The logged channel ``name``, or None if the controller does not log it."""
        return self.channels.get(name)

    def metrics(self) -> dict:
        """The metrics of every sample.

        :func:`elregion.simulation.metrics.compute_metrics` of the arrays, or the
        :attr:`full_rate_metrics` of a run that kept only some samples.
        """
        if self.full_rate_metrics is not None:
            return dict(self.full_rate_metrics)
        from elregion.simulation.metrics import compute_metrics  # metrics reads the result

        return compute_metrics(self)


def _per_sample(setup: Setup) -> tuple[int, int, int]:
    """Values a run holds per sample: (logged, kept reference, loop inputs)."""
    n, m = setup.robot.n, setup.robot.task.dim
    channels = sum(math.prod(ch.shape) for ch in setup.controller.channels.values())
    logged = 6 * n + m + 3 + 2 + channels + len(setup.regions)
    return logged, 2 * n + m + 3, 2 * (3 * n + 12 + 3 * m) + 4 * n


def _rows(setup: Setup) -> int:
    return int(round(setup.scenario.duration / setup.scenario.dt)) + 1


def log_every(setup: Setup) -> int:
    """The run keeps one sample in this many in its logs.

    The scenario's ``log_every``, or (null) the fewest whose logs fit in
    :data:`LOG_BUDGET_BYTES`.
    """
    every = setup.scenario.log_every
    if every is not None:
        return int(every)
    logged, refs, _ = _per_sample(setup)
    return thinning(_rows(setup), 8 * 1.5 * (logged + refs), LOG_BUDGET_BYTES)


def run_bytes(setup: Setup) -> int:
    """What a run of ``setup`` holds at its peak [bytes], estimated from what it logs.

    Every kept sample holds the plant's state and torques (6 n values), the task coordinates
    and tool position, the measure, the regions' ρ, the controller's channels and the
    reference; the chunk that runs (:data:`~elregion.simulation.chunks.CHUNK_SAMPLES` at most)
    holds those at every sample and the loop's inputs twice (Python's arrays and the loop's);
    the metrics work on copies of a few of them (×1.5). A run of one chunk: 1.5 KB a sample
    on the exoskeleton (354 MB of peak RSS measured for 200 s, before the chunks).
    """
    logged, refs, inputs = _per_sample(setup)
    rows = _rows(setup)
    if rows <= CHUNK_SAMPLES:
        return int(8 * rows * (logged + inputs) * 1.5)
    kept = (rows - 1) // log_every(setup) + 2
    return int(8 * 1.5 * (kept * (logged + refs) + CHUNK_SAMPLES * (logged + inputs)))


def _available_bytes() -> int | None:
    """The memory the system could give now (Linux's MemAvailable), or None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def check_memory(setup: Setup) -> None:
    """Refuse, before it starts, a run whose logs would not fit in the memory available.

    Raises:
        InvalidParameter: The run would need more than the system has available now.
    """
    from elregion.exceptions import InvalidParameter

    available = _available_bytes()
    needed = run_bytes(setup)
    if available is not None and needed > available:
        sc = setup.scenario
        raise InvalidParameter(
            "duration", sc.duration,
            f"a run whose logs fit in memory: {sc.duration:g} s at dt = {sc.dt:g} s holds about "
            f"{needed / 2**30:.1f} GiB, and {available / 2**30:.1f} GiB are available "
            "(shorten it, or split it into several runs)")


def loop_inputs(setup: Setup) -> tuple[int, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """What a run of ``setup`` draws before it starts: (steps, t, noise_q, noise_dq).

    ``t`` [s] has steps + 1 samples; the measurement noise [rad], [rad/s] is drawn from the
    scenario's seed, shape (steps + 1, n), or None without noise.
    """
    sc, n = setup.scenario, setup.robot.n
    steps = int(round(sc.duration / sc.dt))
    t = np.arange(steps + 1) * sc.dt
    rng = np.random.default_rng(sc.seed)
    plant = sc.plant
    noise_q = rng.normal(scale=plant.noise_q, size=(steps + 1, n)) if plant.noise_q else None
    noise_dq = rng.normal(scale=plant.noise_dq, size=(steps + 1, n)) if plant.noise_dq else None
    return steps, t, noise_q, noise_dq


def _bands(setup: Setup, regions: list) -> np.ndarray:
    """Tool-distance bands of the regions of a planar task (NaN rows otherwise)."""
    robot = setup.robot
    out = np.full((len(regions), 2), np.nan)
    if robot.task.position_axes.shape[0] != 2:
        return out
    base = robot.base_point()
    for i, region in enumerate(regions):
        band = region.task_band(robot, base)
        if band is not None:
            out[i] = band
    return out


def simulate(setup: Setup, *, progress: Callable[[int, int], None] | None = None
             ) -> SimulationResult:
    """Run the closed loop of ``setup``.

    Args:
        setup: From :func:`build`.
        progress: Called as ``progress(k, total)`` every 1000 samples.

    Returns:
        The result, up to the divergence if the run diverged.
    """
    sc = setup.scenario
    robot, controller = setup.robot, setup.controller
    channel_info = dict(controller.channels)
    check_memory(setup)
    steps = _rows(setup) - 1
    every = log_every(setup)
    # The controller's trajectory: the one it tracks (set on it after the build, that one).
    trajectory = controller.trajectory if controller.trajectory is not None else \
        setup.trajectory
    stepper = _plant_of(setup)
    limit = setup.torque_limit
    regions = setup.regions
    start = time.perf_counter()
    run = _run(setup, stepper, steps, trajectory, every, progress)
    wall = time.perf_counter() - start
    if progress is not None:
        progress(steps if not run.diverged else run.last, steps)
    logs = run.logs
    result = SimulationResult(
        robot=robot.name,
        controller=controller.name,
        preset=setup.preset,
        scenario=scenario_to_dict(sc),
        joint_names=tuple(robot.joint_names),
        task_axes=robot.task.axes,
        t=logs["t"],
        q=logs["q"],
        dq=logs["dq"],
        q_d=logs["q_d"],
        dq_d=logs["dq_d"],
        x=logs["x"],
        x_d=logs["x_d"],
        p=logs["p"],
        p_d=logs["p_d"],
        tau=logs["tau"],
        tau_cmd=logs["tau_cmd"],
        gravity=logs["gravity"],
        s=logs["s"],
        rho=logs["rho"],
        channels=run.channels,
        channel_info=channel_info,
        region_kinds=tuple(r.kind for r in regions),
        region_names=tuple(r.describe() for r in regions),
        region_radii=np.array([r.radius for r in regions]),
        region_bands=_bands(setup, regions),
        push_bands=_bands(setup, setup.control_regions),
        base_point=robot.base_point(),
        torque_limit=limit.copy(),
        position_axes=robot.task.position_axes.copy(),
        orientation_error=logs.get("rot"),
        diverged=run.diverged,
        diverged_at=run.diverged_at,
        wall_time=wall,
        period=trajectory.period,
        joint_limit_excess=logs["excess"],
        engine=stepper.engine,
        log_every=every,
        full_rate_metrics=run.metrics,
    )
    # Not a field (not saved, not compared): what elregion.export_html draws the robot from.
    object.__setattr__(result, "_setup", setup)
    return result


_PYTHON_PLANTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_PYTHON_PLANTS_LOCK = threading.Lock()


def _plant_lock(stepper: Plant) -> threading.Lock | None:
    """A lock for a plant written in Python (it keeps one state: one run at a time)."""
    if isinstance(stepper, PinocchioPlant):
        return None
    with _PYTHON_PLANTS_LOCK:
        return _PYTHON_PLANTS.setdefault(stepper, threading.Lock())


def _run(setup: Setup, stepper: Plant, steps: int, trajectory: Any, every: int,
         progress: Callable[[int, int], None] | None) -> Streamed:
    """The closed loop in the compiled core (src/core/loop.cpp), the GIL released, in chunks.

    :func:`~elregion.simulation.chunks.run_chunks` runs it.

    Every 1000 samples it takes the GIL to let a Ctrl-C through (a KeyboardInterrupt raised
    from inside the run) and to call ``progress(k, steps)``; an exception ``progress`` raises
    ends the run and is raised here. The regions' ρ is taken afterwards from the logged states.
    """
    from elregion.core import load_core

    core = load_core()
    sc, robot = setup.scenario, setup.robot
    spec = core.LoopSpec()
    spec.steps, spec.delay = steps, sc.plant.delay
    spec.q0, spec.dq0 = setup.q0, setup.dq0
    spec.torque_limit = setup.torque_limit
    spec.plant = stepper.plant_spec()
    spec.measure = SingularityMeasure(robot, setup.report.measure).kind
    spec.divergence_speed = DIVERGENCE_SPEED
    lock = _plant_lock(stepper)
    if lock is not None:
        lock.acquire()
    try:
        return run_chunks(setup, stepper, steps, trajectory, every, spec, core, progress)
    finally:
        if lock is not None:
            lock.release()


def _plant_of(setup: Setup) -> Plant:
    """The setup's plant, or one built afresh if the setup's pieces were replaced since."""
    plant = getattr(setup, "plant", None)
    sc = setup.scenario
    if plant is not None and plant.robot is setup.robot and plant.params == sc.plant and \
            plant.dt == sc.dt and np.array_equal(plant.torque_limit, setup.torque_limit):
        return plant
    return make_plant(setup.robot, sc.plant, dt=sc.dt, torque_limit=setup.torque_limit)
