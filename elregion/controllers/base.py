"""The controller interface shared by AFRBC and the baselines.

A controller maps a measured state and the reference to a joint torque. Adaptive controllers
also give the rate of their parameters Θ̂ (the adaptation law as a state derivative, as in
python-control's adaptive examples): :meth:`Controller.compute` returns both, the simulator
integrates the rate, and :meth:`Controller.step` does the same for a real-time loop.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from elregion.exceptions import InvalidParameter
from elregion.robot import Robot
from elregion.trajectories import JointTrajectory, Reference, sample_reference

__all__ = ["Controller", "Output"]


class Output(NamedTuple):
    """What a controller computes at one sample.

    Attributes:
        tau: Torque to apply [N·m], saturated at the torque limits, shape (n,).
        tau_raw: Torque before saturation [N·m], shape (n,).
        theta_rate: dΘ̂/dt of an adaptive controller (same shape as Θ̂), else None.
        log: Named scalars or small arrays worth logging (tuned coefficients, ...).
    """

    tau: np.ndarray
    tau_raw: np.ndarray
    theta_rate: np.ndarray | None = None
    log: dict | None = None


class Controller(ABC):
    """Base class of every controller.

    Args:
        model: The robot model the controller believes in (it may have a mass error); the
            controller never sees the plant.
        torque_limit: Saturation of the output [N·m], shape (n,) (default: the URDF effort).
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
        self.theta: np.ndarray | None = None
        self._trajectory: JointTrajectory | None = None
        self._last_t: float | None = None
        self._last_rate: np.ndarray | None = None

    def __repr__(self) -> str:
        return f"{type(self).__name__}(robot={self.model.name!r}, n={self.model.n})"

    # -------------------------------------------------------------- the interface
    @abstractmethod
    def compute(self, t: float, q: np.ndarray, dq: np.ndarray, ref: Reference) -> Output:
        """Torque (and parameter rate) at a measured state.

        Args:
            t: Time [s].
            q: Measured joint positions [rad], shape (n,).
            dq: Measured joint velocities [rad/s], shape (n,).
            ref: The reference at ``t``.
        """

    def reset(self) -> None:
        """Forget the internal state (adaptive parameters, filters)."""
        self._last_t = None
        self._last_rate = None

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray, ref: Reference) -> np.ndarray:
        """The saturated torque [N·m] of :meth:`compute`."""
        return self.compute(t, q, dq, ref).tau

    def parameter_rate(self, t: float, q: np.ndarray, dq: np.ndarray,
                       ref: Reference) -> np.ndarray | None:
        """dΘ̂/dt of :meth:`compute` (None for a non-adaptive controller)."""
        return self.compute(t, q, dq, ref).theta_rate

    def integrate(self, rate: np.ndarray | None, dt: float) -> None:
        """Advance the adaptive parameters by one explicit step: Θ̂ ← Θ̂ + dt·rate."""
        if rate is not None and self.theta is not None:
            self.theta = self.theta + dt * rate

    def saturate(self, tau: np.ndarray) -> np.ndarray:
        """Clip a torque to the limits."""
        return np.maximum(np.minimum(tau, self.torque_limit), self._neg_limit)

    # -------------------------------------------------------------- real-time use
    def set_trajectory(self, trajectory: JointTrajectory) -> None:
        """The trajectory :meth:`step` tracks."""
        self._trajectory = trajectory
        self.reset()

    def step(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """One control step on a measured state, as a real-time loop on hardware calls it.

        The reference comes from :meth:`set_trajectory`; the adaptive parameters are integrated
        over the time since the previous call and kept inside the controller.

        Args:
            t: Time [s] (monotonic).
            q: Measured joint positions [rad], shape (n,).
            dq: Measured joint velocities [rad/s], shape (n,).

        Returns:
            The torque to send [N·m], shape (n,).
        """
        if self._trajectory is None:
            raise InvalidParameter("trajectory", None, "a trajectory set with set_trajectory()")
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        if self._last_t is not None:
            dt = t - self._last_t
            if dt < 0:
                raise InvalidParameter("t", t, f"a time after the previous call ({self._last_t})")
            # Explicit Euler, as the simulator does: the rate of the previous sample over dt.
            self.integrate(self._last_rate, dt)
        ref = sample_reference(self.model, self._trajectory, np.array([t])).at(0)
        out = self.compute(t, q, dq, ref)
        self._last_rate = out.theta_rate
        self._last_t = t
        return out.tau
