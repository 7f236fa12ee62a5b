"""The controller contract: a pure output function and an explicit state.

Every controller, built-in or registered by a user, has the same four calls::

    ctrl.set_trajectory(trajectory)         # what to track
    state = ctrl.initial_state()            # the controller's memory, as a value
    out = ctrl.compute(t, q, dq, state)     # pure: changes neither ctrl nor state
    state = ctrl.advance(state, out, dt)    # the next state: Θ̂ integrated, filters updated

``compute`` returns an :class:`Output` whose ``tau`` [N·m] is the torque to apply. Called twice
with the same arguments it gives bit-identical results, however often it is asked, so a query
can never change what the arm receives. Everything that carries over from one sample to the
next — adaptive parameters, filters, the side a push points to — lives in the state, which
``advance`` alone moves forward (python-control's ``NonlinearIOSystem`` keeps its update law
apart from its output in the same way). The simulator calls ``compute`` then ``advance`` once
per control period.

On hardware, :meth:`Controller.step` does both from measured samples, keeping the state inside
the controller: it advances the previous sample's state by the time since it, then computes —
on the reference of the set trajectory, or of a target streamed with the call
(``step(t, q, dq, target=x_d)``: a teleoperation device's, a planner's), whose joint reference
the inverse kinematics of :mod:`elregion.trajectories.task` solves from the previous call's.

Each controller declares the signals it logs (:attr:`Controller.channels`: name → shape, unit,
doc); ``compute`` puts their values in ``Output.log`` and the simulator records them as
``result.channels[name]``.

The simulator's closed loop is the compiled core's (:mod:`elregion.core`). A built-in law runs
there as it is; any other controller — a user's, or a subclass of a built-in that replaces
``compute``, ``advance`` or ``initial_state`` — joins the same loop through a trampoline
(:class:`~elregion.controllers.adapter.LoopAdapter`) that calls its own methods, so nothing a
user overrides is skipped.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from elregion.exceptions import InvalidMeasurement, InvalidParameter
from elregion.robot import Robot
from elregion.scenario.params import SafetyParams
from elregion.trajectories import (
    IKSettings,
    Reference,
    TaskPath,
    TaskTrajectory,
    Trajectory,
    check_trajectory,
    solve_path,
)

__all__ = ["Channel", "Controller", "Output", "reference_tuple"]

_NO_LOG: Mapping[str, Any] = {}
_ZERO_TWIST = np.zeros(6)
_ZERO_TWIST.setflags(write=False)


@dataclass(frozen=True)
class Channel:
    """A signal a controller logs at every sample.

    Attributes:
        shape: Shape of one sample's value: ``()`` for a scalar, ``(k,)`` for a vector.
        unit: Its unit (``"N·m"``, ``"rad/s"``, ``"-"``).
        doc: What it is, in a few words (plot labels use it).
        labels: Names of the components of a vector channel (joint or region names), if any.
    """

    shape: tuple[int, ...]
    unit: str
    doc: str
    labels: tuple[str, ...] = ()


class Output(NamedTuple):
    """What a controller computes at one sample.

    Attributes:
        tau: Torque to apply [N·m], saturated at the torque limits, shape (n,).
        tau_raw: Torque before saturation [N·m], shape (n,).
        log: Values of the declared channels (name → scalar or array).
        update: What :meth:`Controller.advance` needs to form the next state (the adaptation
            rate, the filters' new values, ...); controller-specific, None for a stateless one.
    """

    tau: np.ndarray
    tau_raw: np.ndarray
    log: Mapping[str, Any] = _NO_LOG
    update: Any = None


class Controller(ABC):
    """Base class of every controller.

    Subclasses implement :meth:`compute` and, if they have memory, :meth:`initial_state` and
    :meth:`advance`. A stateless controller keeps the defaults (its state is ``None``).

    Args:
        model: The robot model the controller believes in (it may have a mass error); the
            controller never sees the plant.
        torque_limit: Saturation of the output [N·m], shape (n,) (default: the URDF effort).

    Raises:
        InvalidParameter: The task cannot be tracked by this robot (m > n), or a bad limit.
    """

    name = "controller"

    def __init__(self, model: Robot, torque_limit: np.ndarray | None = None) -> None:
        model.require_task_rank()
        self.model = model
        limit = model.effort if torque_limit is None else np.asarray(torque_limit, dtype=float)
        if limit.shape != (model.n,) or np.any(~(limit > 0)):
            raise InvalidParameter("torque_limit", limit.tolist(),
                                   f"{model.n} limits > 0 [N·m]")
        self.torque_limit = limit
        self._neg_limit = -limit
        self._trajectory: Trajectory | None = None
        self._stepper: Any = None  # the core's hardware call (elregion._core.Controller), lazily
        self._ik_settings = IKSettings()
        self._streamed = False  # the hardware call has streamed a target since the reset
        self.safety = SafetyParams()  # the hardware call's safety layer (set_safety)
        self.period = 0.001  # [s] the control period the safety layer expects

    def __repr__(self) -> str:
        return f"{type(self).__name__}(robot={self.model.name!r}, n={self.model.n})"

    # -------------------------------------------------------------- the contract
    @property
    def channels(self) -> Mapping[str, Channel]:
        """The signals :meth:`compute` logs (name → :class:`Channel`); none by default."""
        return {}

    def initial_state(self) -> Any:
        """The state before the first sample (None for a stateless controller)."""
        return None

    @abstractmethod
    def compute(self, t: float, q: np.ndarray, dq: np.ndarray, state: Any,
                ref: Reference | None = None) -> Output:
        """The output at a measured state; pure (changes neither the controller nor ``state``).

        Args:
            t: Time [s].
            q: Measured joint positions [rad], shape (n,).
            dq: Measured joint velocities [rad/s], shape (n,).
            state: From :meth:`initial_state` or :meth:`advance`.
            ref: The reference at ``t``; None: from the trajectory of :meth:`set_trajectory`
                (the simulator passes the reference it sampled in advance, the same values).
        """

    def advance(self, state: Any, out: Output, dt: float) -> Any:
        """The state after the sample ``out`` was computed from, ``dt`` [s] later."""
        return state

    def core_law(self, *, weak: bool = False) -> Any:
        """This controller as the core's loop runs it (``elregion._core.Law``).

        A built-in law gives the core's own; any other controller, a trampoline that calls its
        :meth:`initial_state`, :meth:`compute` and :meth:`advance`
        (:class:`~elregion.controllers.adapter.LoopAdapter`).
        ``weak``: the trampoline holds this controller weakly (the controller's own hardware
        call, which it owns: a strong reference would be a cycle through C++ that Python's
        garbage collector cannot see).
        """
        law = self._builtin_law()
        if law is not None:
            return law
        from elregion.controllers.adapter import LoopAdapter
        from elregion.core import load_core

        # A channel of no values (AFRBC's k_x without task regions: shape (0,)) has no column
        # in the flat layout, and the trampoline takes dimensions from 1: it is left out there,
        # and the loop's result still gives it, empty, from ``channels``.
        channels = [(name, tuple(ch.shape)) for name, ch in self.channels.items()
                    if math.prod(ch.shape) > 0]
        return load_core().PythonLaw(LoopAdapter(self, weak=weak), channels, self.model.n,
                                     self.model.task.dim)

    def _builtin_law(self) -> Any:
        """The core's law of a built-in controller (None: the controller is Python's)."""
        return None

    def core_spec(self) -> dict | None:
        """What the core builds this controller's law from; None for one written in Python.

        The spec ``_core.make_law`` reads, and an exported file's ``controller``.
        """
        return None

    def unflatten(self, flat: np.ndarray) -> dict:
        """The channels' values of one sample from their flat layout (channel after channel)."""
        out, start = {}, 0
        for name, ch in self.channels.items():
            size = math.prod(ch.shape)
            part = flat[start:start + size]
            out[name] = float(part[0]) if not ch.shape else part.reshape(ch.shape)
            start += size
        return out

    # -------------------------------------------------------------- helpers for subclasses
    def set_trajectory(self, trajectory: Trajectory | TaskPath, *,
                       q_start: np.ndarray | None = None, dt: float = 0.001) -> None:
        """The trajectory to track; forgets the state :meth:`step` kept.

        Args:
            trajectory: An :class:`elregion.Trajectory` (a joint trajectory, a solved task
                path, or a class of one's own implementing ``joint(t)``), or a task-space
                path (:class:`elregion.TaskPath`), whose joint reference is solved here on
                this controller's model from ``q_start``.
            q_start: The posture a task-space path is solved from [rad], shape (n,) (the
                arm's, when it starts).
            dt: The grid a task-space path is solved on [s].

        Raises:
            InvalidTrajectory: Not a trajectory (the message says what it lacks), or a
                task-space path without ``q_start``.
            InvalidParameter: Its ``joint(t)`` does not fit this robot.
        """
        if isinstance(trajectory, TaskPath) and q_start is not None:
            trajectory = solve_path(self.model, trajectory, q_start, dt=dt,
                                    settings=self._ik_settings)
        self._trajectory = check_trajectory(trajectory, self.model)
        if isinstance(trajectory, TaskTrajectory):  # a streamed target is solved the same way
            self._ik_settings = trajectory.settings
        self._stepper = None
        self.reset()

    @property
    def trajectory(self) -> Trajectory | None:
        """The trajectory set with :meth:`set_trajectory`, or None."""
        return self._trajectory

    @property
    def ik_settings(self) -> IKSettings:
        """How a streamed target's joint reference is solved (those of a set task path)."""
        return self._ik_settings

    @ik_settings.setter
    def ik_settings(self, settings: IKSettings) -> None:
        if not isinstance(settings, IKSettings):
            raise InvalidParameter("ik_settings", settings, "an elregion.IKSettings")
        self._ik_settings = settings
        self._stepper = None
        self.reset()

    @property
    def target_residual(self) -> float | None:
        """How far [m] the last streamed target was from reach: its IK's task error.

        None before any streamed target.
        """
        if self._streamed and self._stepper is not None:
            return float(self._stepper.target_residual)
        return None

    def reference(self, t: float) -> Reference:
        """The reference of the trajectory at time ``t`` [s] (:meth:`Trajectory.sample`).

        Raises:
            InvalidParameter: No trajectory was set.
        """
        if self._trajectory is None:
            raise InvalidParameter("trajectory", None, "a trajectory set with set_trajectory()")
        return self._trajectory.sample(self.model, np.array([float(t)])).at(0)

    def check_measurement(self, t: float, q: np.ndarray, dq: np.ndarray
                          ) -> tuple[float, np.ndarray, np.ndarray]:
        """``t`` as a float, ``q`` and ``dq`` as float arrays of shape (n,), all finite.

        Raises:
            InvalidMeasurement: A value is missing, not finite or of the wrong shape.
        """
        t, q, dq = self._as_sample(t, q, dq)
        if not np.isfinite(t):
            raise InvalidMeasurement("t", t, "a finite time [s]")
        for name, v, unit in (("q", q, "rad"), ("dq", dq, "rad/s")):
            if not np.all(np.isfinite(v)):
                raise InvalidMeasurement(name, v.tolist(), f"{self.model.n} finite values [{unit}]")
        return t, q, dq

    def saturate(self, tau: np.ndarray) -> np.ndarray:
        """Clip a torque to the limits."""
        return np.maximum(np.minimum(tau, self.torque_limit), self._neg_limit)

    # -------------------------------------------------------------- real-time use
    def set_safety(self, safety: SafetyParams | None = None, period: float | None = None
                   ) -> None:
        """The safety layer of :meth:`step` and the control period [s] it expects.

        See :mod:`elregion.controllers.safety`; forgets the state :meth:`step` kept.
        :func:`elregion.build` sets the scenario's ``safety`` section and ``dt``; a controller
        made by hand has the defaults and a 1 ms period.
        """
        if safety is not None:
            if not isinstance(safety, SafetyParams):
                raise InvalidParameter("safety", safety, "an elregion SafetyParams")
            self.safety = safety
        if period is not None:
            if not (np.isfinite(period) and 0 < period <= 1.0):
                raise InvalidParameter("period", period, "a control period in (0, 1] s")
            self.period = float(period)
        self._stepper = None
        self.reset()

    def safety_spec(self) -> dict:
        """The resolved safety layer (limits, rates, guard, brake, watchdog) the core reads."""
        from elregion.controllers.safety import safety_spec

        return safety_spec(self.safety, self.model, self.torque_limit, self.period)

    def reset(self) -> None:
        """Forget the state that :meth:`step` keeps (the next call starts afresh, ``normal``)."""
        self._streamed = False
        if self._stepper is not None:
            self._stepper.reset()

    @property
    def mode(self) -> str:
        """The mode of :meth:`step`'s last output: ``normal``, ``hold`` or ``brake``."""
        return "normal" if self._stepper is None else str(self._stepper.mode)

    @property
    def fault(self) -> str | None:
        """Why the last output was not ``normal``, or None.

        One of ``invalid_sample``, ``missed_sample``, ``gap``, ``stuck_encoder``, ``law``,
        ``velocity``.
        """
        return None if self._stepper is None else self._stepper.fault

    def resume(self) -> None:
        """Back to ``normal`` after a brake.

        The law starts afresh at the next sample; the output moves on from the brake's within
        the rate limit.
        """
        if self._stepper is not None:
            self._stepper.resume()

    def missed(self, t: float) -> np.ndarray:
        """The torque [N·m] for a period without a measurement at ``t`` [s].

        The last torque held, then the brake (the law is not stepped).
        """
        return self._hardware().missed(float(t))

    def step(self, t: float, q: np.ndarray, dq: np.ndarray, *, target: Any = None,
             target_velocity: Any = None, target_acceleration: Any = None) -> np.ndarray:
        """One control step on a measured state, as a real-time loop on hardware calls it.

        The state of the previous call is advanced by the time since it (the update law of
        that sample over the interval, as the simulator does), then the torque is computed,
        then it passes the safety layer (:meth:`set_safety`). Every controller runs in the
        compiled core's hardware call (``elregion::Controller``, the one a C++ program links):
        a built-in law as it is (a few microseconds; float64 arrays of shape (n,) are taken as
        they are, anything else is converted first), a controller written in Python through
        its :meth:`initial_state`, :meth:`compute` and :meth:`advance`.

        Without ``target`` the reference is the set trajectory's at ``t``. With it, the
        reference is the joint reference of that target, solved by the inverse kinematics of a
        task path (:mod:`elregion.trajectories.task`, the settings :attr:`ik_settings`) from the
        previous call's q_d — continuous from call to call, and from the set trajectory when a
        loop switches to streamed targets; at the first call, from the measured ``q``. Its
        task error is :attr:`target_residual`.

        A sample that is not finite, runs back in time or comes from a stuck encoder, or whose
        torque is not finite, leaves the controller's state exactly as it was; the watchdog
        answers it with the last torque for ``safety.hold_periods`` periods, then with the
        brake (:attr:`mode`, :attr:`fault`, :meth:`resume`). With ``safety.on_invalid:
        raise`` it raises :class:`InvalidMeasurement` instead.

        Args:
            t: Time [s], not before the previous call's.
            q: Measured joint positions [rad], shape (n,).
            dq: Measured joint velocities [rad/s], shape (n,).
            target: The task frame's desired position, in task coordinates [m], shape (m,), for
                a position task; a ``pinocchio.SE3`` or a 4×4 homogeneous matrix for a pose task.
            target_velocity: Its velocity: task coordinates [m/s] (m,) for a position task, the
                world-aligned twist [v; ω] [m/s, rad/s] (6,) for a pose task (default: at rest).
            target_acceleration: Its acceleration, likewise [m/s², rad/s²] (default: zero).

        Returns:
            The torque to send [N·m], shape (n,).

        Raises:
            InvalidMeasurement: ``q`` or ``dq`` has the wrong shape or is not real (complex,
                bool, text), or the target is not finite; with ``on_invalid: raise``, also a
                sample the watchdog would hold through.
            InvalidParameter: No trajectory was set (and no target given), or a target of the
                wrong kind.
        """
        if target is not None:
            return self._step_target(t, q, dq, target, target_velocity, target_acceleration)
        if self._trajectory is None:
            raise InvalidParameter("trajectory", None, "a trajectory set with set_trajectory() "
                                   "(or a target: step(t, q, dq, target=x_d))")
        stepper = self._hardware()
        try:
            return self._core_step(stepper, t, q, dq)
        except TypeError:  # not float64 arrays: converted and checked, then the same call
            t, q, dq = self._as_sample(t, q, dq)
            return self._core_step(stepper, t, q, dq)

    def _as_sample(self, t: float, q: Any, dq: Any) -> tuple[float, np.ndarray, np.ndarray]:
        """``t`` as a float, ``q`` and ``dq`` as float64 arrays of shape (n,).

        A NaN is left to the watchdog.

        Raises:
            InvalidMeasurement: Not real numbers, or the wrong shape.
        """
        n = self.model.n
        for name, v in (("q", q), ("dq", dq)):
            kind = np.asarray(v).dtype.kind
            if kind not in "iuf":  # complex (its imaginary part), bool, text: not a measurement
                raise InvalidMeasurement(name, v, f"{n} real numbers (not {np.asarray(v).dtype})")
        try:
            t = float(t)
            q = np.ascontiguousarray(q, dtype=float)
            dq = np.ascontiguousarray(dq, dtype=float)
        except (TypeError, ValueError) as e:
            raise InvalidMeasurement("sample", (t, q, dq), "a time [s] and two arrays of "
                                     f"{n} numbers") from e
        for name, v, unit in (("q", q, "rad"), ("dq", dq, "rad/s")):
            if v.shape != (n,):
                raise InvalidMeasurement(name, v.shape, f"shape ({n},) [{unit}]")
        return t, q, dq

    def _core_step(self, stepper: Any, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        if stepper.has_trajectory:
            return stepper.step(t, q, dq)
        # A trajectory of one's own: its reference sampled here, the law in the core (a
        # non-finite t is the watchdog's to answer: any reference does).
        at = float(t) if np.isfinite(t) else 0.0
        return stepper.step_with(t, q, dq, reference_tuple(self.reference(at)))

    def _hardware(self) -> Any:
        """The core's hardware call of this controller (``elregion._core.Controller``)."""
        if self._stepper is not None:
            return self._stepper
        from elregion.core import arm_model, load_core

        stepper = load_core().Controller(self.core_law(weak=True), arm_model(self.model),
                                         self.safety_spec())
        core_trajectory = None if self._trajectory is None else \
            self._trajectory.core_trajectory()
        if core_trajectory is not None:
            stepper.set_trajectory(core_trajectory)
        self._stepper = stepper
        return stepper

    # -------------------------------------------------------------- streamed targets
    def _target_arrays(self, target: Any, velocity: Any, acceleration: Any) -> tuple:
        """The target as the core takes it, float64 arrays.

        A position task: ``(x (m,), None, ẋ (m,), ẍ (m,))``; a pose task: ``(p (3,), R (3, 3),
        twist (6,), acceleration (6,))``, the rates world-aligned [v; ω].
        """
        model, m = self.model, self.model.task.dim
        if model.task.kind == "pose":
            rotation = getattr(target, "rotation", None)
            if rotation is not None and hasattr(target, "translation"):  # pinocchio.SE3
                p, R = target.translation, rotation
            else:
                T = np.asarray(target, dtype=float)
                if T.shape != (4, 4):
                    raise InvalidParameter("target", T.shape, "a pinocchio.SE3 or a 4x4 "
                                           "homogeneous matrix for a pose task")
                p, R = np.ascontiguousarray(T[:3, 3]), np.ascontiguousarray(T[:3, :3])

            def rate(v: Any, label: str) -> np.ndarray:
                if v is None:
                    return _ZERO_TWIST
                if type(v) is np.ndarray and v.dtype == np.float64 and v.shape == (6,):
                    return v if v.flags.c_contiguous else np.ascontiguousarray(v)
                if hasattr(v, "linear") and hasattr(v, "angular"):  # pinocchio.Motion
                    v = np.concatenate([np.asarray(v.linear), np.asarray(v.angular)])
                out = np.ascontiguousarray(np.asarray(v, dtype=float)).ravel()
                if out.shape != (6,):
                    raise InvalidParameter(label, np.shape(v), "the world-aligned twist [v; ω] "
                                           "(6,) [m/s, rad/s] of a pose target")
                return out

            return p, R, rate(velocity, "target_velocity"), rate(acceleration,
                                                                  "target_acceleration")

        def coords(v: Any, label: str) -> np.ndarray:
            if v is None:
                return np.zeros(m)
            if type(v) is np.ndarray and v.dtype == np.float64 and v.shape == (m,) and \
                    v.flags.c_contiguous:
                return v
            kind = np.asarray(v).dtype.kind
            out = np.ascontiguousarray(np.asarray(v, dtype=float)).ravel() \
                if kind in "iuf" else None
            if out is None or out.shape != (m,):
                raise InvalidParameter(label, np.shape(v), f"{m} task coordinates "
                                       f"({', '.join(model.task.axes)}) of a position task")
            return out

        return coords(target, "target"), None, coords(velocity, "target_velocity"), \
            coords(acceleration, "target_acceleration")

    def _step_target(self, t: float, q: np.ndarray, dq: np.ndarray, target: Any,
                     velocity: Any, acceleration: Any) -> np.ndarray:
        x, R, dx, ddx = self._target_arrays(target, velocity, acceleration)
        stepper = self._hardware()
        if not stepper.has_ik:
            stepper.set_ik(self._ik_settings.core_ik(self.model))
        try:
            tau = self._core_target(stepper, t, q, dq, x, R, dx, ddx)
        except TypeError:  # not float64 arrays: converted and checked, then the same call
            t, q, dq = self._as_sample(t, q, dq)
            tau = self._core_target(stepper, t, q, dq, x, R, dx, ddx)
        self._streamed = True
        return tau

    @staticmethod
    def _core_target(stepper: Any, t: float, q: np.ndarray, dq: np.ndarray, x: np.ndarray,
                     R: np.ndarray | None, dx: np.ndarray, ddx: np.ndarray) -> np.ndarray:
        if R is None:
            return stepper.step_position(t, q, dq, x, dx, ddx)
        return stepper.step_pose(t, q, dq, x, R, dx, ddx)


def reference_tuple(ref: Reference) -> tuple:
    """A reference as the core takes it: (q_d, dq_d, ddq_d, p_d, R_d, x_d, dx_d, ddx_d)."""
    return (ref.q_d, ref.dq_d, ref.ddq_d, ref.p_d, ref.R_d, ref.x_d, ref.dx_d, ref.ddx_d)
