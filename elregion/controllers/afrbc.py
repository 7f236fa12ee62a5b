r"""The adaptive fuzzy-region-based controller (AFRBC) of the paper, Sec. IV, for n joints.

With the region push Δε_q (27) and the task pull Δε_x (28) of :mod:`elregion.potentials`:

.. math::
    A_1 = Δε_q + J^T Δε_x \quad (34), \qquad α_1 = v − A_1 \quad (33), \qquad z_2 = q̇ − α_1,

    τ = −A_1 − K_2 z_2 + \hat f − Λ\,\mathrm{sat}(z_2/φ) \quad (42), \qquad
    \dot{\hat Θ}_{:,j} = −Γ\, ξ_j\, z_{2j} \quad (43).

(33) divides by the row vector A1ᵀ; it is read as the minimum-norm correction of a nominal
velocity v0 that satisfies A1ᵀv = s = Δε_xᵀẋ_d (up to ε), which is what the Lyapunov derivation
(31)–(35) needs: v = v0 + A1 (s − A1ᵀv0)/(A1ᵀA1 + ε). The choices of v0 (``alpha1``):

* ``min_norm`` — v0 = 0, the plain minimum-norm solution v = A1 s/(A1ᵀA1 + ε) (DESIGN §2.3);
  it gives v → 0 on the trajectory (A1 → 0) and is ill-conditioned there;
* ``projected`` — v0 = q̇_d;
* ``resolved`` — v0 = J#ẋ_d (+ the null-space part of q̇_d), the resolved rate at the actual
  configuration with Nakamura/Chiaverini variable damping, so an offset in joint space built up
  while the push held the arm out of a region is not carried along by q̇_d;
* ``simple`` — v = q̇_d without the correction (V̇1 then has the bounded extra term A1ᵀq̇_d − s).

The feedforward f̂ estimates Mα̇1 + Cα1 + G (41): ``fuzzy`` is the paper's Θ̂ᵀξ alone;
``nominal_fuzzy`` adds Pinocchio's nominal model M̂α̇1 + Ĉα1 + Ĝ and lets Θ̂ᵀξ learn the
residual; ``nominal`` is the model alone. Θ̂ is kept in the box |Θ̂| ≤ θ_max by projection
(the rate of an entry at its bound that points outward is zeroed), so it is bounded by
construction and V̇ ≤ 0 still holds. The switching term Λ sgn(z2) is smoothed by a boundary
layer φ (``boundary_layer``; 0 gives the paper's sgn). The sign of the update law is the
paper's: with τ = … + Θ̂ᵀξ and Θ̃ = Θ̂ − Θ*, (43) cancels z2ᵀΘ̃ᵀξ in V̇ (the sign error of
DESIGN §2.4 is in (47)).

For a redundant robot (n > m) the push and a posture term k(q − q_d) act in the null space of
the task, N = I − Jᵀ(JJᵀ + λ²I)⁻¹J, so the task keeps priority. ``external_push = "full"`` lets
the push of external regions (and of the one region of the coupled sets, when any of them is
external) act in the full joint space instead, where it may move the tool.

The distance to a set has a kink on it (|q_j − c|, or σ_min), so on the set measurement noise
decides which side the push points to, and the side flips from sample to sample. Closer than
ρ = ``side_band`` the push keeps the side it had at the previous sample. Like the caps, this
departs from the proof's push −∇P_s, and only where the arm has crossed the set within that
band.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from elregion.config import AFRBCParams, RegionParams, TaskSpaceParams, per_joint
from elregion.controllers.base import Controller, Output
from elregion.fuzzy import (
    FuzzyBasis,
    JointGaussianBasis,
    RegionTuner,
    kp_system,
    kx_system,
    table_i_system,
    table_ii_system,
)
from elregion.potentials import TaskRegionShape, region_push_factor, task_pull
from elregion.robot import Robot
from elregion.singularity import JointRegion, wrap_angle
from elregion.trajectories import Reference

__all__ = ["AFRBC"]


class AFRBC(Controller):
    """Adaptive fuzzy-region-based control.

    Args:
        model: The controller's robot model (may carry a mass error).
        regions: Joint-space singular regions (:func:`elregion.singularity.make_regions`).
        task_regions: Internal task-space regions (18)–(19).
        region_params: Joint-space potential parameters.
        task_params: Task-space potential parameters.
        params: Controller parameters.
        q_range: Per-joint [lo, hi] of the approximator's q sets [rad], shape (n, 2), used when
            ``params.q_range`` is null.
        torque_limit: Output saturation [N·m] (default: the URDF effort).
        name: ``"afrbc"`` or ``"region"`` (fixed coefficients).
    """

    name = "afrbc"

    def __init__(
        self,
        model: Robot,
        regions: Sequence,
        task_regions: Sequence[TaskRegionShape],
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
        self.regions = list(regions)
        self.task_regions = list(task_regions)
        self.rp, self.tp, self.p = region_params, task_params, params
        # K2 null: the inertia-weighted gain K2(q) = κ M̂(q), a velocity loop of bandwidth κ in
        # every direction. A diagonal K2 that suits the heavy joints makes the light, coupled
        # directions (a stretched Panda's) far faster than 1 kHz sampling allows.
        self.K2_matrix = params.K2 is None
        if self.K2_matrix:
            self.K2 = params.K2_bandwidth * np.diag(model.mass_matrix(model.q_home)).copy()
        else:
            self.K2 = per_joint(params.K2, n, "afrbc.K2")
        if params.gamma is None:
            self.gamma = params.gamma_inertia * np.diag(model.mass_matrix(model.q_home)).copy()
        else:
            self.gamma = per_joint(params.gamma, n, "afrbc.gamma")
        if params.Lambda is None:
            # With K2(q) = κ M̂(q) the switching term is off unless asked for; with a diagonal K2,
            # Λ sat(z2/φ) adds at most half of K2 inside the boundary layer.
            self.Lambda = np.zeros(n) if self.K2_matrix else 0.5 * self.K2 * max(
                params.boundary_layer, 1e-3)
        else:
            self.Lambda = per_joint(params.Lambda, n, "afrbc.Lambda")
        self.redundant = n > model.task.dim
        # Redundant robot, external pushes in the full joint space rather than the null space.
        self._external_full = self.redundant and params.external_push == "full"
        self._pos_rows = model.task.position_rows
        mp = int(self._pos_rows.sum())
        # The translation rows come first in every task space (x, y, z, then rx, ry, rz).
        self._pos_slice = slice(0, mp)
        self._diag_m = np.diag_indices(model.task.dim)
        self._eye_n = np.eye(n)
        self._scales = [r.scale for r in self.regions]
        self._radii = [r.radius for r in self.regions]
        self._tuners = [self._make_tuner(r) for r in self.regions]
        self._build_approximator(q_range)
        self.reset()

    # -------------------------------------------------------------- construction
    def _make_tuner(self, region):
        rp = self.rp
        fixed = rp.beta if region.kind == "external" else rp.eta
        if rp.tuning == "off":
            return lambda q, dq, rho, approach, v=fixed: v
        if rp.tuning == "tables" and isinstance(region, JointRegion):
            j, c = region.joint, region.value
            if region.kind == "external":
                return lambda q, dq, rho, approach: table_i_system(
                    wrap_angle(q[j] - c), dq[j])
            return lambda q, dq, rho, approach: table_ii_system(
                wrap_angle(q[j] - c + np.pi), dq[j])
        tuner = RegionTuner(region.kind, rate_scale=rp.rate_scale, out_max=rp.beta_max)
        return lambda q, dq, rho, approach: tuner(rho, approach)

    def _build_approximator(self, q_range: np.ndarray | None) -> None:
        p, model = self.p, self.model
        n = model.n
        self.use_nominal = p.feedforward in ("nominal", "nominal_fuzzy")
        self.use_fuzzy = p.feedforward in ("fuzzy", "nominal_fuzzy")
        if p.q_range is not None:
            qr = np.tile(np.asarray(p.q_range, dtype=float), (n, 1))
        elif q_range is not None:
            qr = np.asarray(q_range, dtype=float)
        else:
            qr = np.stack([model.sample_lower, model.sample_upper], axis=1)
        dqr = np.asarray(p.dq_range, dtype=float)
        with_dq = p.inputs == "q_dq"
        self._with_dq = with_dq
        if not self.use_fuzzy:
            self.bases: list[FuzzyBasis] = []
            self.rule_count = 0
            return
        if p.approximator == "full":
            specs = [(float(lo), float(hi), p.sets) for lo, hi in qr]
            if with_dq:
                specs += [(float(dqr[0]), float(dqr[1]), p.sets)] * n
            self.bases = [FuzzyBasis(specs, p.basis_sigma)]
            self.rule_count = self.bases[0].rule_count
        else:
            self.joint_basis = JointGaussianBasis(
                qr, p.sets, p.basis_sigma, tuple(dqr) if with_dq else None, p.basis_sigma)
            self.bases = []
            self.rule_count = self.joint_basis.rule_count * n

    def reset(self) -> None:
        """Θ̂ = 0, filters cleared."""
        super().reset()
        if self.bases:
            rows = self.bases[0].rule_count
        elif self.use_fuzzy:
            rows = self.joint_basis.rule_count
        else:
            rows = 0
        self.theta = np.zeros((rows, self.model.n)) if self.use_fuzzy else None
        self._alpha1_prev: np.ndarray | None = None
        self._alpha1_dot = np.zeros(self.model.n)
        self._t_prev: float | None = None
        self._filtered: dict[str, dict[int, float]] = {}
        self._t_filter: float | None = None
        # The side of each region the push points to (a sign, or the last gradient used).
        self._side: dict[int, float | np.ndarray] = {}
        self._push_full: np.ndarray | None = None

    # -------------------------------------------------------------- the law
    def _basis(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """ξ, shape (R, n): column j is the basis joint j's estimate uses."""
        if self.p.approximator == "full":
            x = np.concatenate([q, dq]) if self._with_dq else q
            xi = self.bases[0](x)
            return np.repeat(xi[:, None], self.model.n, axis=1)
        return self.joint_basis(q, dq)

    def _smooth(self, key: str, index: int, value: float, t: float) -> float:
        """First-order low-pass of a tuned coefficient (time constant ``tuning_filter``)."""
        tau = self.p.tuning_filter
        if tau <= 0.0:
            return value
        state = self._filtered.setdefault(key, {})
        last = state.get(index)
        if last is None or self._t_filter is None or t <= self._t_filter:
            state[index] = value
            return value
        h = t - self._t_filter
        state[index] = last + (h / (tau + h)) * (value - last)
        return state[index]

    def _joint_push(self, q: np.ndarray, dq: np.ndarray, t: float = 0.0):
        """Δε_q (27) with the tuned β/η; returns (push, P_s, ρ per region, coefficients)."""
        rp = self.rp
        push = np.zeros(self.model.n)
        # With external_push "full" the external regions' push goes here, to act in the full
        # joint space; the rest goes through the task's null space (None: nothing does).
        self._push_full = full = np.zeros(self.model.n) if self._external_full else None
        potential = 0.0
        rhos, coeffs = [], []
        for i, (region, tuner, b) in enumerate(zip(self.regions, self._tuners, self._radii)):
            if isinstance(region, JointRegion):
                # ρ = d/b along one joint: scalar arithmetic, no gradient vector.
                j = region.joint
                d = q[j] - region.value
                if region.revolute:
                    d = (d + math.pi) % (2 * math.pi) - math.pi
                rho = abs(d) / b
                rhos.append(rho)
                if rho >= 1.0:
                    self._side.pop(i, None)
                    coeffs.append(1.0)
                    continue
                sign = 1.0 if d >= 0 else -1.0
                if rho < rp.side_band and i in self._side:
                    sign = float(self._side[i])  # near the set the side is kept, not re-read
                self._side[i] = sign
                coef = self._smooth("region", i, float(tuner(q, dq, rho, -sign * dq[j])), t)
                factor, pot = region_push_factor(rho, region.scale, coef, rp.alpha_s, rp.N)
                g = factor * sign / b
                if abs(g) > rp.push_max:
                    g = math.copysign(rp.push_max, g)
                if full is not None and region.kind == "external":
                    full[j] += g
                else:
                    push[j] += g
            else:
                # The measure's value first: its gradient (kinematic Hessian) only when inside.
                rho = region.rho(q)
                rhos.append(rho)
                if rho >= 1.0:
                    self._side.pop(i, None)
                    coeffs.append(1.0)
                    continue
                rho, grad = region.distance(q)
                last = self._side.get(i)
                if rho < rp.side_band and isinstance(last, np.ndarray) and grad @ last < 0.0:
                    grad = -grad  # the measure has a kink at the set: keep the side
                self._side[i] = grad
                coef = self._smooth("region", i, float(tuner(q, dq, rho, -b * float(grad @ dq))),
                                    t)
                factor, pot = region_push_factor(rho, region.scale, coef, rp.alpha_s, rp.N)
                g = factor * grad
                norm = math.sqrt(float(g @ g))
                if norm > rp.push_max:
                    g = g * (rp.push_max / norm)
                if full is not None and region.kind == "external":
                    full += g
                else:
                    push += g
            coeffs.append(coef)
            potential += pot
        return push, potential, rhos, coeffs

    def compute(self, t: float, q: np.ndarray, dq: np.ndarray, ref: Reference) -> Output:
        """Torque (42) and the adaptation rate (43) at a measured state."""
        model, p, tp = self.model, self.p, self.tp
        terms = model.update(q, dq, dynamics=self.use_nominal or self.K2_matrix,
                             jacobian_dot=False)
        J = terms.J
        eps_q, p_s, rhos, coeffs = self._joint_push(q, dq, t)

        # Task-space pull (28) with the tuned k_p, k_x.
        dx = model.task_error(terms.p, terms.R, ref.p_d, ref.R_d)
        xdot = J @ dq
        ddx = xdot - ref.dx_d
        pos = self._pos_slice
        e_vec, de_vec = dx[pos], ddx[pos]
        e = math.sqrt(float(e_vec @ e_vec))
        if tp.tune_kp:
            de = float(e_vec @ de_vec) / e if e > 1e-12 else math.sqrt(float(de_vec @ de_vec))
            k_p = self._smooth("k_p", 0, float(kp_system(e, de)), t)
        else:
            k_p = tp.k_p
        x_pos = terms.x[pos]
        k_x = []
        if self.task_regions:
            v_pos = xdot[pos]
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
                    k_x.append(self._smooth("k_x", i, float(kx_system(dist - region.a, approach)),
                                            t))
        pull = task_pull(dx, x_pos, self._pos_rows, self.task_regions, k_p, k_x,
                         alpha_x=tp.alpha_x, radius=tp.radius, N=self.rp.N, Ne=tp.Ne,
                         printed=tp.printed)
        eps_x = pull.pull
        task_term = J.T @ eps_x
        size = math.sqrt(float(task_term @ task_term))
        if size > tp.pull_max:  # a bounded pull: Δε_x scaled, its direction kept
            eps_x = eps_x * (tp.pull_max / size)
            task_term = task_term * (tp.pull_max / size)

        # A1 (34); for a redundant robot the push and the posture act in the task's null space.
        if self.redundant:
            JJt = J @ J.T
            JJt[self._diag_m] += p.null_damping**2
            N_proj = self._eye_n - J.T @ np.linalg.solve(JJt, J)
            A1 = task_term + N_proj @ (eps_q + p.posture_gain * (q - ref.q_d))
            if self._push_full is not None:
                A1 += self._push_full
        else:
            A1 = eps_q + task_term

        # Virtual control α1 (33).
        s = float(eps_x @ ref.dx_d)
        a2 = float(A1 @ A1)
        if p.alpha1 == "min_norm":
            v = A1 * (s / (a2 + p.alpha1_eps))
        elif p.alpha1 == "simple":
            v = ref.dq_d
        else:
            v0 = ref.dq_d if p.alpha1 == "projected" else self._resolved_rate(J, ref)
            v = v0 + A1 * ((s - float(A1 @ v0)) / (a2 + p.alpha1_eps))
        alpha1 = v - A1
        z2 = dq - alpha1

        # Feedforward f̂ ≈ Mα̇1 + Cα1 + G (41).
        rate = None
        if self.use_nominal:
            ff = terms.M @ self._alpha1_rate(t, alpha1, ref) + terms.C @ alpha1 + terms.G
        else:
            ff = np.zeros(model.n)
        if self.use_fuzzy and self.theta is not None:
            xi = self._basis(q, dq)
            ff += (self.theta * xi).sum(axis=0)
            rate = xi * (-(self.gamma * z2))
            # Projection onto |Θ̂| ≤ θ_max: no outward rate at the bound.
            if self._theta_peak >= p.theta_max:
                at_bound = (np.abs(self.theta) >= p.theta_max) & (rate * self.theta > 0)
                rate[at_bound] = 0.0

        if p.boundary_layer > 0:
            robust = self.Lambda * np.minimum(np.maximum(z2 * (1.0 / p.boundary_layer), -1.0), 1.0)
        else:
            robust = self.Lambda * np.sign(z2)
        damping = self.p.K2_bandwidth * (terms.M @ z2) if self.K2_matrix else self.K2 * z2
        tau_raw = -A1 - damping + ff - robust
        log = {
            "coefficients": coeffs,
            "rho": rhos,
            "k_p": k_p,
            "k_x": k_x,
            "push_norm": math.sqrt(float(eps_q @ eps_q) + (
                0.0 if self._push_full is None else float(self._push_full @ self._push_full))),
            "theta_norm": self._theta_norm,
            "potential": p_s + pull.potential,
            "z2": z2,
            "A1": A1,
            "alpha1": alpha1,
            "eps_x": eps_x,
            "s": s,
        }
        self._t_filter = t
        return Output(self.saturate(tau_raw), tau_raw, rate, log)

    def _alpha1_rate(self, t: float, alpha1: np.ndarray, ref: Reference) -> np.ndarray:
        """α̇1: differentiated and low-passed, or the reference acceleration q̈_d."""
        p = self.p
        if p.alpha_dot == "reference":
            return ref.ddq_d
        if self._alpha1_prev is not None and self._t_prev is not None and t > self._t_prev:
            h = t - self._t_prev
            k = h / (p.alpha_dot_filter + h)
            self._alpha1_dot = self._alpha1_dot + ((alpha1 - self._alpha1_prev) * (k / h)
                                                   - self._alpha1_dot * k)
        self._alpha1_prev, self._t_prev = alpha1, t
        return self._alpha1_dot

    def _resolved_rate(self, J: np.ndarray, ref: Reference) -> np.ndarray:
        """v0 = J# ẋ_d (+ the null-space part of q̇_d), J# damped near singularities.

        J# = Jᵀ(JJᵀ + λ²I)⁻¹ with λ² = λ_max²(1 − (σ_min/ε)²) below σ_min = ε (Nakamura and
        Chiaverini's variable damping), so v0 stays bounded at a singular configuration.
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
        if JJt.shape[0] == 2:
            a, c = a + lam2, c + lam2
            det = a * c - b * b
            x0, x1 = float(ref.dx_d[0]), float(ref.dx_d[1])
            w = np.array([(c * x0 - b * x1) / det, (a * x1 - b * x0) / det])
        else:
            w = np.linalg.solve(JJt, ref.dx_d)
        v0 = J.T @ w
        if self.redundant:
            J_pinv_J = J.T @ np.linalg.solve(JJt, J)
            v0 = v0 + ref.dq_d - J_pinv_J @ ref.dq_d
        return v0

    @property
    def _theta_peak(self) -> float:
        return float(np.abs(self.theta).max()) if self.theta is not None and self.theta.size \
            else 0.0

    @property
    def _theta_norm(self) -> float:
        if self.theta is None:
            return 0.0
        return math.sqrt(float((self.theta * self.theta).sum()))

    def integrate(self, rate: np.ndarray | None, dt: float) -> None:
        """Θ̂ ← clip(Θ̂ + dt·rate, −θ_max, θ_max)."""
        if rate is not None and self.theta is not None:
            theta = self.theta + dt * rate
            if math.isfinite(self.p.theta_max):  # clipping at ±inf changes nothing
                theta = np.minimum(np.maximum(theta, -self.p.theta_max), self.p.theta_max)
            self.theta = theta
