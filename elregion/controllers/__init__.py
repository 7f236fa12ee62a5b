"""Controllers: AFRBC and the baselines a control engineer would compare it with.

Every controller follows the contract of :mod:`elregion.controllers.base` (``initial_state``,
pure ``compute``, ``advance``) and is selected by its registered name
(:mod:`elregion.registry`):

* ``afrbc`` — the adaptive fuzzy-region-based controller (:class:`AFRBC`);
* ``region`` — the same with fixed coefficients (no fuzzy tuning): the paper's predecessors;
* ``dls`` — task-space computed torque with a damped least-squares inverse, variable damping;
* ``pinv`` — the same with the plain inverse Jacobian;
* ``transpose`` — Jacobian-transpose PD with gravity compensation.
"""

from elregion.controllers.afrbc import AFRBC, AFRBCState
from elregion.controllers.base import Channel, Controller, Output
from elregion.controllers.dls import InverseJacobianControl
from elregion.controllers.transpose import TransposeControl

__all__ = [
    "AFRBC",
    "AFRBCState",
    "Channel",
    "Controller",
    "InverseJacobianControl",
    "Output",
    "TransposeControl",
]
