r"""The adaptive fuzzy-region-based controller (AFRBC) of the paper, Sec. IV, for n joints.

With the region push Δε_q (27) (:mod:`.push`) and the task pull Δε_x (28)
(:func:`elregion.regions.potentials.task_pull`):

.. math::
    A_1 = Δε_q + J^T Δε_x \quad (34), \qquad α_1 = v − A_1 \quad (33), \qquad z_2 = q̇ − α_1,

    τ = −A_1 − K_2 z_2 + \hat f − Λ\,\mathrm{sat}(z_2/φ) \quad (42), \qquad
    \dot{\hat Θ}_{:,j} = −Γ\, ξ_j\, z_{2j} \quad (43).

(33) divides by the row vector A1ᵀ; it is read as the minimum-norm correction of a nominal
velocity v0 that satisfies A1ᵀv = s = Δε_xᵀẋ_d (up to ε), which is what the Lyapunov derivation
(31)–(35) needs: v = v0 + A1 (s − A1ᵀv0)/(A1ᵀA1 + ε). The choices of v0 (``alpha1``):

* ``min_norm`` — v0 = 0, the plain minimum-norm solution v = A1 s/(A1ᵀA1 + ε); it gives v → 0
  on the trajectory (A1 → 0) and is ill-conditioned there;
* ``projected`` — v0 = q̇_d;
* ``resolved`` — v0 = J#ẋ_d (+ the null-space part of q̇_d), the resolved rate at the actual
  configuration with Nakamura/Chiaverini variable damping, so an offset in joint space built up
  while the push held the arm out of a region is not carried along by q̇_d;
* ``simple`` — v = q̇_d without the correction (V̇1 then has the bounded extra term A1ᵀq̇_d − s).

The feedforward f̂ estimates Mα̇1 + Cα1 + G (41): ``fuzzy`` is the paper's Θ̂ᵀξ alone;
``nominal_fuzzy`` adds Pinocchio's nominal model M̂α̇1 + Ĉα1 + Ĝ and lets Θ̂ᵀξ learn the
residual; ``nominal`` is the model alone (:mod:`.approximator` for Θ̂). The switching term
Λ sgn(z2) is smoothed by a boundary layer φ (``boundary_layer``; 0 gives the paper's sgn). The
sign of the update law is the paper's: with τ = … + Θ̂ᵀξ and Θ̃ = Θ̂ − Θ*, (43) cancels z2ᵀΘ̃ᵀξ
in V̇ (the printed proof's sign error is in (47)).

For a redundant robot (n > m) the push and a posture term k(q − q_d) act in the null space of
the task, N = I − Jᵀ(JJᵀ + λ²I)⁻¹J, so the task keeps priority. ``external_push = "full"`` lets
the push of external regions (and of the one region of the coupled sets, when any of them is
external) act in the full joint space instead, where it may move the tool.

The state (:class:`~.state.AFRBCState`) holds Θ̂, the low-passed coefficients β/η, k_p, k_x,
the α̇1 filter and the side each push pointed to; :meth:`AFRBC.compute` reads it and
:meth:`AFRBC.advance` alone moves it forward.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np

from elregion.controllers.afrbc import afrbc_setup
from elregion.controllers.base import Channel, Controller, Output
from elregion.core import arm_model, load_core
from elregion.fuzzy import kp_system, kx_system
from elregion.regions import Region, TaskSpaceRegion
from elregion.regions.potentials import task_pull
from elregion.robot import Robot
from elregion.scenario.params import AFRBCParams, RegionParams, TaskSpaceParams
from elregion.trajectories import Reference
from tests.reference.approximator import Approximator
from tests.reference.loop_rate import boundary_layer, pull_scale
from tests.reference.observer import MeasurementFilter, predict_present
from tests.reference.push import PushResult, RegionPushes, push_norm
from tests.reference.state import AFRBCState, AFRBCUpdate, lowpass

__all__ = ["ReferenceAFRBC"]

class ReferenceAFRBC(Controller):
    """Adaptive fuzzy-region-based control, in Python: the oracle of the core's law.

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
    """

    name = "afrbc"
    THETA_LOG_LIMIT = 512  # Θ̂ is logged whole up to this many weights (‖Θ̂‖ always)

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
        n = model.n
        # The quantities the law derives from its parameters come from the core's law, where
        # they are computed (in one place): this class is the oracle of the law, not of them.
        self.compiled = load_core().AFRBCLaw(arm_model(model), afrbc_setup(
            model, regions, task_regions, region_params, task_params, params,
            self.torque_limit, q_range))
        gains = self.compiled.gains
        task_params = dataclasses.replace(task_params, radius=gains["tracking_radius"])
        self.rp, self.tp, self.p = region_params, task_params, params
        self.tracking_radius = float(gains["tracking_radius"])  # [m]
        self.task_regions = list(task_regions)
        self.w_A = float(gains["w_A"])
        self.K2_matrix = bool(gains["K2_matrix"])
        self.K2 = np.asarray(gains["K2"], dtype=float)
        self.gamma = np.asarray(gains["gamma"], dtype=float)
        self.Lambda = np.asarray(gains["Lambda"], dtype=float)
        self.derived_layer = bool(gains["derived_layer"])
        self.switching = bool(gains["switching"])
        self.delay = int(gains["delay"])
        self.redundant = bool(gains["redundant"])
        self.measurement_filter = MeasurementFilter(params.velocity_filter,
                                                    params.position_bandwidth)
        self.predict = bool(gains["predict"])  # without a velocity filter, nothing to predict for
        # The torque budget: what the push and pull may command on top of holding the arm.
        self.budget = None if gains["budget"] is None else np.asarray(gains["budget"])
        # On a redundant arm the push acts in the task's null space: the task keeps priority.
        self._yield = bool(gains["yield"])
        self._push_band = float(gains["push_band"])
        self.guard = bool(gains["guard"])
        self.pushes = RegionPushes(regions, region_params, n,
                                   full_external=self.redundant and params.external_push == "full",
                                   tuning_filter=params.tuning_filter,
                                   coefficient_max=self.compiled.coefficient_max)
        self._pos_rows = model.task.position_rows
        # The translation rows come first in every task space (x, y, z, then rx, ry, rz).
        self._pos_slice = slice(0, int(self._pos_rows.sum()))
        self._diag_m = np.diag_indices(model.task.dim)
        self._eye_n = np.eye(n)
        self.use_nominal = params.feedforward in ("nominal", "nominal_fuzzy")
        self.approximator: Approximator | None = None
        if params.feedforward in ("fuzzy", "nominal_fuzzy"):
            if params.q_range is not None:
                qr = np.tile(np.asarray(params.q_range, dtype=float), (n, 1))
            elif q_range is not None:
                qr = np.asarray(q_range, dtype=float)
            else:
                qr = np.stack([model.sample_lower, model.sample_upper], axis=1)
            theta_max = np.asarray(gains["theta_max"], dtype=float)
            self.approximator = Approximator(params, qr, self.gamma, theta_max)
        self.rule_count = 0 if self.approximator is None else self.approximator.rule_count
        names = tuple(r.describe() for r in self.regions)
        self._channels = {
            "coefficients": Channel((len(self.regions),), "-", "tuned β (external) / η "
                                    "(internal) of each region", names),
            "k_p": Channel((), "-", "tuned k_p of the tracking region"),
            "k_x": Channel((len(self.task_regions),), "-", "tuned k_x of each internal task "
                           "region", tuple(r.describe() for r in self.task_regions)),
            "theta_norm": Channel((), "N·m", "‖Θ̂‖ of the fuzzy approximator"),
            "push_norm": Channel((), "rad/s", "‖Δε_q‖ of the region push"),
            "potential": Channel((), "-", "P_s + P_x"),
            "z2": Channel((n,), "rad/s", "velocity error z2 = q̇ − α1", tuple(model.joint_names)),
            "A1": Channel((n,), "rad/s", "A1 = Δε_q + JᵀΔε_x of (34)", tuple(model.joint_names)),
            "alpha1": Channel((n,), "rad/s", "virtual control α1 of (33)",
                              tuple(model.joint_names)),
            "s": Channel((), "-", "s = Δε_xᵀẋ_d of (33)"),
            "budget_scale": Channel((), "-", "share of the pull's torque kept when it was fitted, "
                                    "after the push, into the torque budget (1: untouched)"),
            "torque_guard": Channel((), "-", "factor on the corrective torque that kept the "
                                    "command within the limits (1: untouched)"),
            "boundary_layer": Channel((), "rad/s", "boundary layer φ of the switching term Λ "
                                      "sat(z2/φ) (inf: no switching term)"),
            "pull_stiffness_scale": Channel((), "-", "share of the task pull kept to hold its "
                                            "joint-space stiffness within the velocity loop's "
                                            "(1: untouched)"),
        }
        if self.approximator is not None and \
                self.approximator.rows * n <= self.THETA_LOG_LIMIT:
            self._channels["theta"] = Channel((self.approximator.rows, n), "N·m",
                                              "fuzzy weights Θ̂ (row: rule, column: joint)")

    @property
    def regions(self) -> list[Region]:
        """The regions the push acts on."""
        return self.pushes.regions

    @property
    def channels(self) -> Mapping[str, Channel]:
        """β/η, k_p, k_x, ‖Θ̂‖, ‖Δε_q‖, the potential, z2, A1, α1 and s at every sample."""
        return self._channels

    # -------------------------------------------------------------- state
    def initial_state(self) -> AFRBCState:
        """Θ̂ = 0; every filter empty; no push side remembered."""
        n, r = self.model.n, len(self.regions)
        theta = np.zeros((0, n)) if self.approximator is None else \
            self.approximator.initial_weights()
        return AFRBCState(t=math.nan, theta=theta, coefficients=np.full(r, math.nan),
                          k_p=math.nan, k_x=np.full(len(self.task_regions), math.nan),
                          alpha1=np.full(n, math.nan), alpha1_dot=np.zeros(n),
                          side=np.zeros((r, n)), q_hat=np.full(n, math.nan),
                          v_hat=np.zeros(n), a_hat=np.zeros((self.delay + 1, n)),
                          d_hat=np.zeros(n))

    def advance(self, state: AFRBCState, out: Output, dt: float) -> AFRBCState:
        """Θ̂ integrated over ``dt`` [s] (explicit Euler, clipped to its box); filters kept."""
        u: AFRBCUpdate = out.update
        theta = state.theta
        if u.theta_rate is not None and self.approximator is not None:
            theta = self.approximator.integrate(theta, u.theta_rate, dt)
        return AFRBCState(t=u.t, theta=theta, coefficients=u.coefficients, k_p=u.k_p,
                          k_x=u.k_x, alpha1=u.alpha1, alpha1_dot=u.alpha1_dot, side=u.side,
                          q_hat=u.q_hat, v_hat=u.v_hat, a_hat=u.a_hat, d_hat=u.d_hat)

    # -------------------------------------------------------------- the law
    def compute(self, t: float, q: np.ndarray, dq: np.ndarray, state: AFRBCState,
                ref: Reference | None = None) -> Output:
        """Torque (42) and the adaptation rate (43) at a measured state."""
        model, p, tp = self.model, self.p, self.tp
        ref = self.reference(t) if ref is None else ref
        h = t - state.t if not math.isnan(state.t) else 0.0
        # The law works on the filtered measurement (observer.py), predicted across its delay to
        # the present; the raw one only feeds the filter.
        q, dq, d_hat = self.measurement_filter(state.q_hat, state.v_hat, state.d_hat,
                                               state.a_hat[0], q, dq, h)
        q_filtered, v_filtered = q, dq
        q, dq = predict_present(state.a_hat, d_hat, h, q, dq)
        terms = model.update(q, dq, dynamics=self.use_nominal or self.K2_matrix,
                             jacobian_dot=False)
        J = terms.J
        pushes = self.pushes(q, dq, h, state.coefficients, state.side, ref.q_d)

        # Task-space pull (28) with the tuned k_p, k_x.
        dx = model.task_error(terms.p, terms.R, ref.p_d, ref.R_d)
        xdot = J @ dq
        pos = self._pos_slice
        e_vec, de_vec = dx[pos], (xdot - ref.dx_d)[pos]
        e = math.sqrt(float(e_vec @ e_vec))
        k_p_state = state.k_p
        if tp.tune_kp:
            de = float(e_vec @ de_vec) / e if e > 1e-12 else math.sqrt(float(de_vec @ de_vec))
            k_p = k_p_state = lowpass(state.k_p, float(kp_system(e, de)), h, p.tuning_filter)
        else:
            k_p = tp.k_p
        x_pos = terms.x[pos]
        k_x, k_x_state = self._task_region_gains(x_pos, xdot[pos], h, state.k_x)
        pull = task_pull(dx, x_pos, self._pos_rows, self.task_regions, k_p, k_x,
                         alpha_x=tp.alpha_x, radius=self.tracking_radius, N=self.rp.N, Ne=tp.Ne,
                         printed=tp.printed)
        eps_x = pull.pull
        task_term = J.T @ eps_x
        size = math.sqrt(float(task_term @ task_term))
        if size > tp.pull_max:  # a bounded pull: Δε_x scaled, its direction kept
            eps_x = eps_x * (tp.pull_max / size)
            task_term = task_term * (tp.pull_max / size)
        # A pull no stiffer in the joints than the velocity loop that follows it holds.
        pull_kept = 1.0
        if not math.isinf(tp.pull_stiffness) and tp.Ne == 2:
            gain = 2.0 * tp.alpha_x * k_p / (self.tracking_radius * self.tracking_radius)
            M = terms.M if terms.M is not None or self.K2_matrix else model.mass_matrix(q)
            pull_kept = pull_scale(J, self.K2_matrix, p.K2_bandwidth, self.K2, M, gain,
                                   tp.pull_stiffness)
            if pull_kept < 1.0:
                eps_x = eps_x * pull_kept
                task_term = task_term * pull_kept

        # The fuzzy residual first: with Ĝ it is what holding the arm costs (the budget below).
        rate = None
        residual = np.zeros(model.n)
        xi = None
        if self.approximator is not None:
            xi = self.approximator.basis(q, dq)
            residual = self.approximator.estimate(state.theta, xi)

        # A1 (34) = push part + pull part; for a redundant robot the push and the posture act in
        # the task's null space.
        if self.redundant:
            JJt = J @ J.T
            JJt[self._diag_m] += p.null_damping**2
            N_proj = self._eye_n - J.T @ np.linalg.solve(JJt, J)
            push_part = N_proj @ (pushes.push + p.posture_gain * (q - ref.q_d))
            if pushes.full is not None:
                push_part = push_part + pushes.full
        else:
            push_part = pushes.push
        if self._yield:
            # Inside a region the push has priority: the pull loses its part that would drive
            # the arm further in (its motion is −pull), so the arm leaves at once instead of
            # fighting; in the push band beyond b it acts whole and the arm rests where push
            # and pull balance.
            task_term = -self._without_inward(-task_term, pushes, band=True)
        # The nominal velocity v0 of (33) first: it does not depend on A1.
        if p.alpha1 == "projected":
            v0 = ref.dq_d
        elif p.alpha1 == "resolved":
            v0 = self._resolved_rate(J, ref, dx, pushes)
        else:
            v0 = None
        budget_scale = 1.0
        if self.budget is not None:
            # τ = c0 − (wI + K2)A1 with c0 = −K2(q̇ − v0) + f̂ (up to the small ĈA1 and the
            # correction of (33)): fit A1 so that τ stays within the limits less the reserve.
            v_ref = ref.dq_d if v0 is None else v0
            c0 = residual + self._feedforward(terms, ref, v_ref, state) - self._damping(
                terms, dq - v_ref)
            push_part, task_term, budget_scale = self._fit_budget(push_part, task_term, c0,
                                                                  terms.M)
            eps_x = eps_x * budget_scale  # for s of (33): the pull's size, roughly
        A1 = push_part + task_term

        # Virtual control α1 (33).
        s = float(eps_x @ ref.dx_d)
        a2 = float(A1 @ A1)
        if p.alpha1 == "min_norm":
            v = A1 * (s / (a2 + p.alpha1_eps))
        elif p.alpha1 == "simple":
            v = ref.dq_d
        else:
            v = v0 + A1 * ((s - float(A1 @ v0)) / (a2 + p.alpha1_eps))
        alpha1 = v - A1
        z2 = dq - alpha1

        # Feedforward f̂ ≈ Mα̇1 + Cα1 + G (41).
        alpha1_dot = state.alpha1_dot
        if self.use_nominal and p.alpha_dot == "filtered":
            alpha1_dot = self._alpha1_rate(alpha1, h, state)
        ff = self._feedforward(terms, ref, alpha1, state, alpha1_dot)
        if xi is not None:
            assert self.approximator is not None  # xi comes from it
            ff += residual
            rate = self.approximator.rate(state.theta, xi, z2)

        phi = self._layer(terms, q, h)
        if phi > 0:
            robust = self.Lambda * np.minimum(np.maximum(z2 * (1.0 / phi), -1.0), 1.0)
        else:
            robust = self.Lambda * np.sign(z2)
        tau_raw = -self.w_A * A1 - self._damping(terms, z2) + ff - robust
        guard = 1.0
        if self.guard:
            tau_raw, guard = self._within_limits(
                tau_raw, residual if terms.G is None else residual + terms.G,
                np.zeros_like(residual) if terms.G is None else terms.G)
        tau = self.saturate(tau_raw)
        # The acceleration the model expects from the torque sent, for the next sample's filter
        # (the learned residual Θ̂ᵀξ stands for what the nominal model misses):
        # M̂⁻¹(τ − Θ̂ᵀξ − Ĉq̇ − Ĝ) from the terms at hand (one small solve instead of another
        # articulated-body pass), or the articulated-body algorithm where they were not needed.
        # The oldest row of the history is used up; the newest is this torque's.
        if not self.predict:
            a_hat = state.a_hat
        else:
            if terms.M is not None and terms.C is not None and terms.G is not None:
                a_new = np.linalg.solve(terms.M, (tau - residual) - (terms.C @ dq + terms.G))
            else:
                a_new = model.forward_dynamics(q, dq, tau - residual)
            a_hat = np.vstack([state.a_hat[1:], a_new[None, :]])
        log = {
            "coefficients": pushes.coefficients,
            "k_p": k_p,
            "k_x": k_x,
            "theta_norm": math.sqrt(float((state.theta * state.theta).sum())),
            "push_norm": push_norm(pushes),
            "potential": pushes.potential + pull.potential,
            "z2": z2,
            "A1": A1,
            "alpha1": alpha1,
            "s": s,
            "theta": state.theta,
            "budget_scale": budget_scale,
            "torque_guard": guard,
            "boundary_layer": phi,
            "pull_stiffness_scale": pull_kept,
        }
        update = AFRBCUpdate(t=t, theta_rate=rate, coefficients=pushes.filtered, k_p=k_p_state,
                             k_x=k_x_state, alpha1=alpha1, alpha1_dot=alpha1_dot,
                             side=pushes.side, q_hat=q_filtered, v_hat=v_filtered,
                             a_hat=a_hat, d_hat=d_hat)
        return Output(tau, tau_raw, log, update)

    def _layer(self, terms, q: np.ndarray, h: float) -> float:
        """φ of the switching term: the user's, or what the loop holds at this sample's M̂(q)."""
        p = self.p
        if not self.derived_layer:
            return float(p.boundary_layer)
        if not self.switching:
            return math.inf
        M = terms.M if terms.M is not None else self.model.mass_matrix(q)
        return boundary_layer(M, self.K2_matrix, p.K2_bandwidth, self.K2, self.Lambda, h,
                              p.loop_gain, p.velocity_noise, p.velocity_filter)

    def _without_inward(self, motion: np.ndarray, pushes: PushResult, *,
                        band: bool) -> np.ndarray:
        """``motion`` without its part that would take the arm further into a region.

        ``motion`` is a joint velocity (or, with a minus sign, the pull, whose motion is −pull;
        pass −pull). With ``band`` the part is removed only inside the singular region itself
        (fully below ρ = 0.9, fading to none at ρ = 1), else wherever the push acts (ρ < 1 of
        the controller's larger region: fully at ρ = 1, fading to none at its edge
        1 + push_margin). The fades keep the result continuous: a switch at an edge, with the
        arm resting near it, chattered at 1 kHz.
        """
        grow = 1.0 + self.rp.push_margin
        for rho, grad, weight in zip(pushes.rho, pushes.side, pushes.weight):
            if band:
                depth = (1.0 - rho * grow) / 0.1  # 1 at ρ_b = 0.9, 0 at ρ_b = 1
            else:
                depth = (1.0 - rho) / self._push_band  # 1 at ρ_b = 1, 0 at 1 + push_margin
            if depth <= 0.0:
                continue
            norm = math.sqrt(float(grad @ grad))
            if norm == 0.0:
                continue
            inward = -float(motion @ grad) / norm  # > 0: towards the set
            if inward > 0.0:
                w = 1.0 if depth >= 1.0 else depth * depth * (3.0 - 2.0 * depth)
                motion = motion + (weight * w * inward / norm) * grad
        return motion

    def _feedforward(self, terms, ref: Reference, alpha1: np.ndarray, state: AFRBCState,
                     alpha1_dot: np.ndarray | None = None) -> np.ndarray:
        """The nominal part of f̂ ≈ M̂α̇1 + Ĉα1 + Ĝ (41) (zero without a nominal model)."""
        if not self.use_nominal:
            return np.zeros(self.model.n)
        if self.p.alpha_dot == "reference":
            acceleration = ref.ddq_d
        else:
            acceleration = state.alpha1_dot if alpha1_dot is None else alpha1_dot
        return terms.M @ acceleration + terms.C @ alpha1 + terms.G

    def _damping(self, terms, z2: np.ndarray) -> np.ndarray:
        """K2 z2 [N·m]: K2 = κM̂(q), or the diagonal K2."""
        if self.K2_matrix:
            return self.p.K2_bandwidth * (terms.M @ z2)
        return self.K2 * z2

    def _torque_image(self, velocity: np.ndarray, M: np.ndarray | None) -> np.ndarray:
        """(wI + K2) u [N·m]: what a part u of A1 commands at rest (τ = −wA1 − K2 z2, z2 = A1)."""
        if self.K2_matrix:
            return self.w_A * velocity + self.p.K2_bandwidth * (M @ velocity)
        return self.w_A * velocity + self.K2 * velocity

    def _from_image(self, image: np.ndarray, M: np.ndarray | None) -> np.ndarray:
        """The w whose torque image is ``image`` (the inverse of :meth:`_torque_image`)."""
        if self.K2_matrix:
            assert M is not None and self.p.K2_bandwidth is not None  # K2 = κM̂(q)
            return np.linalg.solve(self.w_A * self._eye_n + self.p.K2_bandwidth * M, image)
        return image / (self.w_A + self.K2)

    def _fit_budget(self, push: np.ndarray, pull: np.ndarray, c0: np.ndarray,
                    M: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, float]:
        """The push, then the pull, fitted so that τ = c0 − (wI + K2)A1 stays in the budget.

        c0 is what the torque is without A1 (feedforward, damping of the velocity error); at
        rest, on a start inside a region, all of (wI + K2)A1 appears in the torque. The push
        keeps the arm out of a region and comes first: scaled as a whole (its direction is the
        way out). The pull gets what remains on each joint, clipped joint by joint, so that a
        joint the push fills does not stop the pull on the others, and the result changes
        continuously. Returns the push, the pull and the share of the pull's torque image that
        was kept (1: untouched).
        """
        lo = np.minimum(c0 - self.budget, 0.0)  # (wI + K2)A1 must lie in [lo, hi]
        hi = np.maximum(c0 + self.budget, 0.0)
        image = self._torque_image(push, M)
        with np.errstate(divide="ignore", invalid="ignore"):
            need = np.where(image > 0, image / hi, np.where(image < 0, image / lo, 0.0))
        peak = float(np.max(need)) if need.size else 0.0
        if peak > 1.0:
            push = push / peak
            image = image / peak
        pull_image = self._torque_image(pull, M)
        kept = np.clip(image + pull_image, lo, hi) - image
        if np.array_equal(kept, pull_image):
            return push, pull, 1.0
        size = float(np.linalg.norm(pull_image))
        share = float(np.linalg.norm(kept)) / size if size > 0 else 1.0
        return push, self._from_image(kept, M), share

    def _within_limits(self, tau: np.ndarray, static: np.ndarray,
                       fallback: np.ndarray) -> tuple[np.ndarray, float]:
        """τ with its part beyond ``static`` scaled (direction kept) to fit the torque limits.

        The last guard of the torque budget: the caps above keep a start inside a region within
        the limits, this keeps anything else (a disturbance, a model error) there too, by one
        factor for every joint rather than by clipping each joint, which would turn the torque.
        Statics the limits cannot hold themselves (Ĝ + Θ̂ᵀξ with the residual wound up in a
        transient) give way to ``fallback``, the model's gravity Ĝ, where the limits hold that:
        the residual is then scaled with the rest.
        """
        over = np.abs(tau) > self.torque_limit
        if not over.any():
            return tau, 1.0
        swap = ~(np.abs(static) <= self.torque_limit) & (np.abs(fallback) <= self.torque_limit)
        static = np.where(swap, fallback, static)
        corrective = tau - static
        limit = np.where(corrective >= 0, self.torque_limit, -self.torque_limit)
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.where(corrective != 0, (limit - static) / corrective, np.inf)
        scale = float(np.clip(np.min(room), 0.0, 1.0))
        return static + scale * corrective, scale

    def _task_region_gains(self, x_pos: np.ndarray, v_pos: np.ndarray, h: float,
                           filtered: np.ndarray) -> tuple[list[float], np.ndarray]:
        """k_x of every internal task region, and the low-pass values to keep."""
        tp = self.tp
        k_x: list[float] = []
        kept = filtered.copy()
        for i, region in enumerate(self.task_regions):
            r_vec = x_pos - region.center
            dist = math.sqrt(float(r_vec @ r_vec))
            if not tp.tune_kx:
                k_x.append(tp.k_x)
            elif dist >= region.a_r:
                # Outside the transition region P_I is constant: k_x acts on nothing, and
                # reads "none" (NA), as the paper's Fig. 14 shows away from the region.
                k_x.append(1.0)
            else:
                approach = float(r_vec @ v_pos) / dist if dist > 1e-12 else 0.0
                kept[i] = lowpass(float(filtered[i]), float(kx_system(dist - region.a, approach)),
                                  h, self.p.tuning_filter)
                k_x.append(float(kept[i]))
        return k_x, kept

    def _alpha1_rate(self, alpha1: np.ndarray, h: float, state: AFRBCState) -> np.ndarray:
        """α̇1 by a low-passed difference of α1 (time constant ``alpha_dot_filter``)."""
        if not h > 0.0 or math.isnan(float(state.alpha1[0])):
            return state.alpha1_dot
        k = h / (self.p.alpha_dot_filter + h)
        return state.alpha1_dot + ((alpha1 - state.alpha1) * (k / h) - state.alpha1_dot * k)

    def _resolved_rate(self, J: np.ndarray, ref: Reference, dx: np.ndarray,
                       pushes: PushResult) -> np.ndarray:
        """v0 = J#(ẋ_d − λ_e Δx) (+ the null-space part of q̇_d), J# damped near singularities.

        J# = Jᵀ(JJᵀ + λ²I)⁻¹ with λ² = λ_max²(1 − (σ_min/ε)²) below σ_min = ε (Nakamura and
        Chiaverini's variable damping), so v0 stays bounded at a singular configuration.

        λ_e (``error_rate``) closes the loop on the task error at the velocity level, in every
        task direction alike. The pull Jᵀ∂P_x/∂x alone corrects an offset at a rate ∝ σ², which
        near a singular region is seconds (on the exoskeleton, 5.7 mm left after the arm was
        held out of the region took 3 s to go). Inside a region the part of this correction
        that would drive the arm further in is removed, as for the pull: there the push decides.
        """
        p = self.p
        JJt = J @ J.T
        if JJt.shape[0] == 2:  # closed forms: this runs at 1 kHz
            a, b, c = float(JJt[0, 0]), float(JJt[0, 1]), float(JJt[1, 1])
            half = 0.5 * (a - c)
            sigma_min = math.sqrt(max(0.5 * (a + c) - math.sqrt(half * half + b * b), 0.0))
        else:
            sigma_min = math.sqrt(max(float(np.linalg.eigvalsh(JJt)[0]), 0.0))
        lam2 = 0.0
        if sigma_min < p.ff_sigma_threshold:
            lam2 = p.ff_lambda_max**2 * (1.0 - (sigma_min / p.ff_sigma_threshold) ** 2)
        JJt[self._diag_m] += lam2
        target = ref.dx_d
        correction = None
        if p.error_rate > 0:
            correction = -p.error_rate * dx
            target = np.stack([ref.dx_d, correction], axis=1)
        if JJt.shape[0] == 2:
            a, c = a + lam2, c + lam2
            det = a * c - b * b
            w = np.array([(c * target[0] - b * target[1]) / det,
                          (a * target[1] - b * target[0]) / det])
        else:
            w = np.linalg.solve(JJt, target)
        rates = J.T @ w
        if correction is None:
            v0 = rates
        else:
            v0 = rates[:, 0] + self._without_inward(rates[:, 1], pushes, band=False)
        if self.redundant:
            J_pinv_J = J.T @ np.linalg.solve(JJt, J)
            v0 = v0 + ref.dq_d - J_pinv_J @ ref.dq_d
        return v0
