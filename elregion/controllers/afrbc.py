r"""The adaptive fuzzy-region-based controller (AFRBC) of the paper, Sec. IV, for n joints.

With the region push Δε_q (27) and the task pull Δε_x (28):

.. math::
    A_1 = Δε_q + J^T Δε_x \quad (34), \qquad α_1 = v − A_1 \quad (33), \qquad z_2 = q̇ − α_1,

    τ = −w A_1 − K_2 z_2 + \hat f − Λ\,\mathrm{sat}(z_2/φ) \quad (42), \qquad
    \dot{\hat Θ}_{:,j} = −Γ\, ξ_j\, z_{2j} \quad (43).

The law runs in the compiled core (``src/core/afrbc.cpp`` and its pieces, see
:mod:`elregion.core`); this class builds it from the scenario's sections — the parameters by
name, the regions, task regions and fuzzy systems as their public specs — and gives it the
controller contract of :mod:`elregion.controllers.base`: :meth:`AFRBC.initial_state`, a pure
:meth:`AFRBC.compute` and :meth:`AFRBC.advance` on an explicit state
(``elregion._core.AFRBCState``, read only), and the fast hardware call :meth:`step`.

Where the law departs from the printed paper, and why, is stated once, in the core's sources and in
the documentation (docs/concepts/law.md, "Every departure from the printed paper"): (33) is read as
the minimum-norm correction of a nominal velocity v0 that makes A1ᵀv = s = Δε_xᵀẋ_d (``alpha1``:
``min_norm``, ``simple``, ``projected``, ``resolved``); f̂ is the fuzzy approximator, Pinocchio's
nominal model, or the model plus a fuzzy residual (``feedforward``); the switching term has a
boundary layer, derived at every sample from what the sampled loop holds (``boundary_layer`` null,
``loop_gain``); the push's stiffness where it starts and the pull's joint-space stiffness are
capped by multiples of the velocity loop's bandwidth (``regions.push_stiffness``,
``task_space.pull_stiffness``); the push and pull are fitted into a torque budget; the law reads a
model-predicted filter of the measurement, predicted across a known measurement delay
(``measurement_delay``) with the torques sent since. For a redundant robot (n > m) the push and a
posture term act in the null space of the task. The readable Python statement of the same law,
operation for operation, is the tests' reference (``tests/reference/afrbc.py``), its oracle.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from elregion.controllers.base import Channel, Controller, Output, reference_tuple
from elregion.core import arm_model, load_core, params_dict
from elregion.fuzzy import RegionTuner, kp_system, kx_system, table_i_system, table_ii_system
from elregion.regions import PASSES, Region, TaskSpaceRegion
from elregion.robot import Robot
from elregion.scenario.params import AFRBCParams, RegionParams, TaskSpaceParams
from elregion.trajectories import Reference

__all__ = ["AFRBC", "TRACKING_RADIUS", "afrbc_setup"]

TRACKING_RADIUS = 1.6  # default tracking-region radius / the robot's reach (exo: 1 m / 0.61 m)

# What each channel of the core's law is (its shape comes from the core).
_CHANNEL_DOCS = {
    "coefficients": ("-", "tuned β (external) / η (internal) of each region"),
    "k_p": ("-", "tuned k_p of the tracking region"),
    "k_x": ("-", "tuned k_x of each internal task region"),
    "theta_norm": ("N·m", "‖Θ̂‖ of the fuzzy approximator"),
    "push_norm": ("rad/s", "‖Δε_q‖ of the region push"),
    "potential": ("-", "P_s + P_x"),
    "z2": ("rad/s", "velocity error z2 = q̇ − α1"),
    "A1": ("rad/s", "A1 = Δε_q + JᵀΔε_x of (34)"),
    "alpha1": ("rad/s", "virtual control α1 of (33)"),
    "s": ("-", "s = Δε_xᵀẋ_d of (33)"),
    "budget_scale": ("-", "share of the pull's torque kept when it was fitted, after the push, "
                          "into the torque budget (1: untouched)"),
    "torque_guard": ("-", "factor on the corrective torque that kept the command within the "
                          "limits (1: untouched)"),
    "boundary_layer": ("rad/s", "boundary layer φ of the switching term Λ sat(z2/φ) (inf: no "
                                "switching term)"),
    "pull_stiffness_scale": ("-", "share of the task pull kept to hold its joint-space "
                                  "stiffness within the velocity loop's (1: untouched)"),
    "theta": ("N·m", "fuzzy weights Θ̂ (row: rule, column: joint)"),
}


def afrbc_setup(model: Robot, regions: Sequence[Region], task_regions: Sequence[TaskSpaceRegion],
                region_params: RegionParams, task_params: TaskSpaceParams, params: AFRBCParams,
                torque_limit: np.ndarray, q_range: np.ndarray | None) -> dict:
    """Everything the core's law is built from, as plain values (see :mod:`elregion.core`)."""
    tuners = {kind: RegionTuner(kind, rate_scale=region_params.rate_scale,
                                out_max=region_params.beta_max) for kind in ("external",
                                                                             "internal")}
    return {
        "afrbc": params_dict(params), "regions": params_dict(region_params),
        "task_space": params_dict(task_params),
        "push_regions": [r.spec() for r in regions],
        "task_regions": [r.spec() for r in task_regions],
        "torque_limit": np.asarray(torque_limit, dtype=float),
        "q_range": None if q_range is None else np.asarray(q_range, dtype=float),
        "kp_system": kp_system.spec(), "kx_system": kx_system.spec(),
        "table_i": table_i_system.spec(), "table_ii": table_ii_system.spec(),
        "tuner_external": tuners["external"].rule_base.spec(),
        "tuner_internal": tuners["internal"].rule_base.spec(),
        "tuner_out_min": tuners["external"].out_min,
    }


class AFRBC(Controller):
    """Adaptive fuzzy-region-based control.

    Args:
        model: The controller's robot model (may carry a mass error).
        regions: Joint-space regions the push acts on (radius (1 + push_margin)·b).
        task_regions: Internal task-space regions (18)–(19).
        region_params: Joint-space potential parameters.
        task_params: Task-space potential parameters.
        params: Controller parameters.
        q_range: Per-joint [lo, hi] of the approximator's q sets [rad], shape (n, 2), used when
            ``params.q_range`` is null (default: the joint sampling range).
        torque_limit: Output saturation [N·m] (default: the URDF effort).
        name: ``"afrbc"`` or ``"region"`` (fixed coefficients).

    Raises:
        InvalidParameter: A region type the core has no law for, a bad limit.
        ValueError: Parameters the core refuses (its message names them).
    """

    name = "afrbc"

    def __init__(
        self,
        model: Robot,
        regions: Sequence[Region],
        task_regions: Sequence[TaskSpaceRegion],
        region_params: RegionParams,
        task_params: TaskSpaceParams,
        params: AFRBCParams,
        *,
        q_range: np.ndarray | None = None,
        torque_limit: np.ndarray | None = None,
        name: str = "afrbc",
    ) -> None:
        super().__init__(model, torque_limit)
        self.name = name
        self.rp, self.tp, self.p = region_params, task_params, params
        self.regions: list[Region] = list(regions)
        # A set the reference may pass through (regions.pass_through) has no task-space region
        # here: it would push the tool away from where the reference goes.
        passes = PASSES[region_params.pass_through]
        self.task_regions: list[TaskSpaceRegion] = [
            t for t in task_regions if t.boundary is None or t.boundary not in passes]
        self.q_range = None if q_range is None else np.asarray(q_range, dtype=float)
        self._setup = afrbc_setup(model, self.regions, self.task_regions, region_params,
                                  task_params, params, self.torque_limit, q_range)
        self.law = load_core().AFRBCLaw(arm_model(model), self._setup)
        self.gains: Mapping[str, Any] = self.law.gains
        self.tracking_radius = float(self.gains["tracking_radius"])  # [m]
        rows = int(self.law.rows) if self.gains["fuzzy"] else 0
        self.rule_count = rows if params.approximator == "full" else rows * model.n
        self._layout = [(name, tuple(shape)) for name, shape in self.law.channels]
        labels = {"coefficients": tuple(r.describe() for r in self.regions),
                  "k_x": tuple(r.describe() for r in self.task_regions),
                  "z2": tuple(model.joint_names), "A1": tuple(model.joint_names),
                  "alpha1": tuple(model.joint_names)}
        self._channels = {name: Channel(shape, *_CHANNEL_DOCS[name], labels.get(name, ()))
                          for name, shape in self._layout}

    @property
    def w_A(self) -> float:
        """The weight w of −wA1 [N·m·s/rad] (derived by the law, see ``gains``)."""
        return float(self.gains["w_A"])

    @property
    def channels(self) -> Mapping[str, Channel]:
        """What the law logs at every sample.

        β/η, k_p, k_x, ‖Θ̂‖, ‖Δε_q‖, the potential, z2, A1, α1, s, the budget's and the guard's
        factors, and Θ̂ itself up to 512 weights.
        """
        return self._channels

    # -------------------------------------------------------------- the contract
    def initial_state(self) -> Any:
        """Θ̂ = 0; every filter empty; no push side remembered."""
        return self.law.initial_state()

    def compute(self, t: float, q: np.ndarray, dq: np.ndarray, state: Any,
                ref: Reference | None = None) -> Output:
        """Torque (42) and the adaptation rate (43) at a measured state; pure."""
        ref = self.reference(t) if ref is None else ref
        tau, tau_raw, flat, update = self.law.compute(
            float(t), np.asarray(q, dtype=float), np.asarray(dq, dtype=float),
            reference_tuple(ref), state)
        return Output(tau, tau_raw, self.unflatten(flat), update)

    def advance(self, state: Any, out: Output, dt: float) -> Any:
        """Θ̂ integrated over ``dt`` [s] (explicit Euler, clipped to its box); filters kept."""
        return self.law.advance(state, out.update, float(dt))

    def core_spec(self) -> dict:
        """What the law is built from, as the core and an exported file read it.

        Its parameters, regions and fuzzy systems (:func:`afrbc_setup`), and its name.
        """
        return {"kind": self.name, "setup": self._setup}

    def _builtin_law(self) -> Any:
        """The law itself, for the loop and the stepper (unless a subclass replaces it)."""
        own = type(self)
        if any(getattr(own, name) is not getattr(AFRBC, name)
               for name in ("compute", "advance", "initial_state")):
            return None
        return self.law.controller()
