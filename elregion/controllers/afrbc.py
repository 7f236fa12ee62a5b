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
the task, N = I − Jᵀ(JJᵀ + λ²I)⁻¹J, so the task keeps priority.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from elregion.config import AFRBCParams, RegionParams, TaskSpaceParams
from elregion.controllers.base import Controller, Output
from elregion.fuzzy import (
    FuzzyBasis,
    RegionTuner,
    kp_system,
    kx_system,
    table_i_system,
    table_ii_system,
)
from elregion.potentials import TaskRegionShape, joint_push, task_pull
from elregion.robot import Robot
from elregion.singularity import JointRegion, wrap_angle
from elregion.trajectories import Reference

__all__ = ["AFRBC"]


def _vector(value: float | Sequence[float], n: int, name: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size == 1:
        arr = np.full(n, float(arr[0]))
    if arr.shape != (n,):
        from elregion.exceptions import InvalidParameter

        raise InvalidParameter(name, arr.tolist(), f"one value or {n} values (one per joint)")
    return arr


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
        if params.K2 is None:
            # Scale with the arm: a closed-loop bandwidth of about 40 rad/s on every joint.
            self.K2 = np.maximum(40.0 * np.diag(model.mass_matrix(model.q_home)), 1.0)
        else:
            self.K2 = _vector(params.K2, n, "afrbc.K2")
        self.Lambda = _vector(params.Lambda, n, "afrbc.Lambda")
        self.redundant = n > model.task.dim
        self._pos_rows = model.task.position_rows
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
            self.bases = []
            for j in range(n):
                specs = [(float(qr[j, 0]), float(qr[j, 1]), p.sets)]
                if with_dq:
                    specs.append((float(dqr[0]), float(dqr[1]), p.sets))
                self.bases.append(FuzzyBasis(specs, p.basis_sigma))
            self.rule_count = sum(b.rule_count for b in self.bases)

    def reset(self) -> None:
        """Θ̂ = 0, filters cleared."""
        super().reset()
        rows = self.bases[0].rule_count if self.bases else 0
        self.theta = np.zeros((rows, self.model.n)) if self.use_fuzzy else None
        self._alpha1_prev: np.ndarray | None = None
        self._alpha1_dot = np.zeros(self.model.n)
        self._t_prev: float | None = None

    # -------------------------------------------------------------- the law
    def _basis(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """ξ, shape (R, n): column j is the basis joint j's estimate uses."""
        if self.p.approximator == "full":
            x = np.concatenate([q, dq]) if self._with_dq else q
            xi = self.bases[0](x)
            return np.repeat(xi[:, None], self.model.n, axis=1)
        cols = [
            b(np.array([q[j], dq[j]]) if self._with_dq else q[j:j + 1])
            for j, b in enumerate(self.bases)
        ]
        return np.stack(cols, axis=1)

    def compute(self, t: float, q: np.ndarray, dq: np.ndarray, ref: Reference) -> Output:
        """Torque (42) and the adaptation rate (43) at a measured state."""
        model, p, rp, tp = self.model, self.p, self.rp, self.tp
        n = model.n
        terms = model.update(q, dq, dynamics=self.use_nominal, jacobian_dot=False)
        J = terms.J

        # Joint-space push (27) with the tuned β/η.
        rhos, grads, coeffs = [], [], []
        for region, tuner, b in zip(self.regions, self._tuners, self._radii):
            rho, g = region.distance(q)
            approach = -b * float(g @ dq)
            rhos.append(rho)
            grads.append(g)
            coeffs.append(float(tuner(q, dq, rho, approach)) if rho < 1.0 else 1.0)
        push = joint_push(rhos, grads, self._scales, coeffs, alpha_s=rp.alpha_s, N=rp.N,
                          push_max=rp.push_max) if self.regions else None
        eps_q = push.push if push is not None else np.zeros(n)

        # Task-space pull (28) with the tuned k_p, k_x.
        dx = model.task_error(terms.p, terms.R, ref.p_d, ref.R_d)
        ddx = J @ dq - ref.dx_d
        pos = self._pos_rows
        e_vec, de_vec = dx[pos], ddx[pos]
        e = float(np.sqrt(e_vec @ e_vec))
        if tp.tune_kp:
            de = float(e_vec @ de_vec) / e if e > 1e-12 else float(np.sqrt(de_vec @ de_vec))
            k_p = float(kp_system(e, de))
        else:
            k_p = tp.k_p
        x_pos = terms.x[pos]
        v_pos = (J @ dq)[pos]
        k_x = []
        for region in self.task_regions:
            if tp.tune_kx:
                r_vec = x_pos - region.center
                dist = float(np.sqrt(r_vec @ r_vec))
                rate = float(r_vec @ v_pos) / dist if dist > 1e-12 else 0.0
                k_x.append(float(kx_system(dist - region.a, rate)))
            else:
                k_x.append(tp.k_x)
        pull = task_pull(dx, x_pos, pos, self.task_regions, k_p, k_x, alpha_x=tp.alpha_x,
                         radius=tp.radius, N=rp.N, Ne=tp.Ne, printed=tp.printed)
        eps_x = pull.pull

        # A1 (34); for a redundant robot the push and the posture act in the task's null space.
        task_term = J.T @ eps_x
        if self.redundant:
            JJt = J @ J.T + p.null_damping**2 * np.eye(J.shape[0])
            N_proj = np.eye(n) - J.T @ np.linalg.solve(JJt, J)
            A1 = task_term + N_proj @ (eps_q + p.posture_gain * (q - ref.q_d))
        else:
            A1 = eps_q + task_term

        # Virtual control α1 (33).
        s = float(eps_x @ ref.dx_d)
        a2 = float(A1 @ A1)
        if p.alpha1 == "min_norm":
            v = A1 * (s / (a2 + p.alpha1_eps))
        elif p.alpha1 in ("projected", "resolved"):
            v0 = ref.dq_d if p.alpha1 == "projected" else self._resolved_rate(J, ref)
            v = v0 + A1 * ((s - float(A1 @ v0)) / (a2 + p.alpha1_eps))
        else:
            v = ref.dq_d
        alpha1 = v - A1
        z2 = dq - alpha1

        # α̇1: differentiated and low-passed, or the reference acceleration.
        if p.alpha_dot == "reference":
            alpha1_dot = ref.ddq_d
        else:
            if self._alpha1_prev is not None and self._t_prev is not None and t > self._t_prev:
                h = t - self._t_prev
                raw = (alpha1 - self._alpha1_prev) / h
                k = h / (p.alpha_dot_filter + h)
                self._alpha1_dot = self._alpha1_dot + k * (raw - self._alpha1_dot)
            alpha1_dot = self._alpha1_dot
            self._alpha1_prev, self._t_prev = alpha1, t

        # Feedforward f̂ ≈ Mα̇1 + Cα1 + G (41).
        ff = np.zeros(n)
        if self.use_nominal:
            ff += terms.M @ alpha1_dot + terms.C @ alpha1 + terms.G
        rate = None
        xi = None
        if self.use_fuzzy:
            xi = self._basis(q, dq)
            ff += np.einsum("rj,rj->j", self.theta, xi)
            rate = -p.gamma * xi * z2[None, :]
            # Projection onto |Θ̂| ≤ θ_max: no outward rate at the bound.
            at_bound = (np.abs(self.theta) >= p.theta_max) & (np.sign(rate) == np.sign(self.theta))
            rate = np.where(at_bound, 0.0, rate)

        if p.boundary_layer > 0:
            robust = self.Lambda * np.clip(z2 / p.boundary_layer, -1.0, 1.0)
        else:
            robust = self.Lambda * np.sign(z2)
        tau_raw = -A1 - self.K2 * z2 + ff - robust
        log = {
            "coefficients": np.array(coeffs),
            "rho": np.array(rhos),
            "k_p": k_p,
            "k_x": np.array(k_x),
            "push_norm": float(np.linalg.norm(eps_q)),
            "pull_norm": float(np.linalg.norm(eps_x)),
            "z2": z2,
            "A1": A1,
            "alpha1": alpha1,
            "eps_x": eps_x,
            "s": s,
            "theta_norm": float(np.linalg.norm(self.theta)) if self.theta is not None else 0.0,
            "potential": (push.potential if push is not None else 0.0) + pull.potential,
        }
        return Output(tau=self.saturate(tau_raw), tau_raw=tau_raw, theta_rate=rate, log=log)

    def _resolved_rate(self, J: np.ndarray, ref: Reference) -> np.ndarray:
        """v0 = J# ẋ_d (+ the null-space part of q̇_d), J# damped near singularities.

        J# = Jᵀ(JJᵀ + λ²I)⁻¹ with λ² = λ_max²(1 − (σ_min/ε)²) below σ_min = ε (Nakamura and
        Chiaverini's variable damping), so v0 stays bounded at a singular configuration.
        """
        p = self.p
        m = J.shape[0]
        sigma_min = float(np.linalg.svd(J, compute_uv=False)[-1])
        lam2 = 0.0
        if sigma_min < p.ff_sigma_threshold:
            lam2 = p.ff_lambda_max**2 * (1.0 - (sigma_min / p.ff_sigma_threshold) ** 2)
        J_pinv = J.T @ np.linalg.inv(J @ J.T + lam2 * np.eye(m))
        v0 = J_pinv @ ref.dx_d
        if self.redundant:
            v0 = v0 + (np.eye(self.model.n) - J_pinv @ J) @ ref.dq_d
        return v0

    def integrate(self, rate: np.ndarray | None, dt: float) -> None:
        """Θ̂ ← clip(Θ̂ + dt·rate, −θ_max, θ_max)."""
        if rate is not None and self.theta is not None:
            self.theta = np.clip(self.theta + dt * rate, -self.p.theta_max, self.p.theta_max)
