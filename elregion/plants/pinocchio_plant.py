"""The Pinocchio plant: RK4 on the articulated-body algorithm of the true model.

``plant.substeps`` classic RK4 steps per control period on Pinocchio's ABA (the plant's own
:class:`~elregion.robot.Robot`, ``plant.armature`` in its ``model.armature``), friction
evaluated at every stage. It is the simulator's plant of before the plant had a layer of its
own, operation for operation: a run gives the same numbers to the last bit. The step runs in
the compiled core when it is built (:mod:`elregion.core`; ``ELREGION_CORE=python`` runs this
Python code, the reference the core is tested against).
"""

from __future__ import annotations

import numpy as np

from elregion.core import plant_core
from elregion.params import PlantParams
from elregion.plants.base import Plant, rk4
from elregion.robot import Robot

__all__ = ["PinocchioPlant"]


class PinocchioPlant(Plant):
    """The true model's dynamics through Pinocchio (see the module docstring).

    Args:
        robot: The plant's robot (the true model, armature applied); it shares its Pinocchio
            data with whoever else evaluates it between steps (the simulator's logging).
        params: The scenario's plant section.
        dt: Control period [s].
        torque_limit: Applied torque limits [N·m], shape (n,) (the simulator saturates).
    """

    engine = "pinocchio"

    def __init__(self, robot: Robot, params: PlantParams, dt: float,
                 torque_limit: np.ndarray) -> None:
        super().__init__(joint_names=robot.joint_names, lower=robot.lower, upper=robot.upper,
                         params=params, dt=dt, torque_limit=torque_limit)
        self.robot = robot
        forward = robot.forward_dynamics
        friction = self.friction

        def accel(q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
            return forward(q, v, friction(tau, v))

        self._accel = accel
        # The same step compiled (elregion.core; None: this Python code runs).
        self.core = plant_core(robot.model, self.viscous, self.coulomb, self.coulomb_speed)

    def _substep(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        if self.core is not None:
            return self.core.rk4(q, v, tau, self.h)
        return rk4(self._accel, q, v, tau, self.h)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) of the plant's model, ``model.armature`` on its diagonal."""
        return self.robot.mass_matrix(q)

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ under the joint torque ``tau`` with the plant's friction [rad/s²]."""
        return self._accel(q, v, tau)
