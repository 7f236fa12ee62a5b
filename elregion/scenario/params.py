"""Parameter sections of a scenario: frozen dataclasses whose fields carry their checks.

Each field is made with :func:`param`, which records its kind (float, int, bool, str, vector,
pair, names), its documentation with the unit, its range and its choices;
:mod:`elregion.scenario.config`
validates every value of a configuration file against that. A user's controller may declare its
parameters as a plain frozen dataclass: :func:`field_meta` infers the kind from each default
(``float``, ``int``, ``bool``, ``str``; a tuple is a vector, ``None`` a nullable number).

Units are SI (rad, m, s, N·m) throughout; each field's unit is in its ``doc``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "MAX_DISCOVERY_SAMPLES",
    "MAX_SAMPLES",
    "AFRBCParams",
    "DLSParams",
    "PlantParams",
    "RegionParams",
    "RegionTunedParams",
    "ServoParams",
    "SingularityParams",
    "TaskSpaceParams",
    "TrajectoryParams",
    "TransposeParams",
    "field_meta",
    "param",
    "per_joint",
]

INF = math.inf
MAX_DISCOVERY_SAMPLES = 20_000  # random starts of the singular-set search (~0.1 s each)
MAX_SAMPLES = 10_000_000  # control samples of one run (2.8 h at 1 kHz)


def param(default: Any, kind: str, doc: str, *, lo: float | None = None, lo_open: bool = False,
          hi: float | None = None, choices: tuple | None = None, even: bool = False,
          nullable: bool = False, inf: bool = False) -> Any:
    """A dataclass field with its checks.

    Args:
        default: Default value (a list becomes a tuple).
        kind: ``float``, ``int``, ``bool``, ``str``, ``vector`` (one number or one per joint),
            ``pair`` ([lo, hi]), ``point`` (a list of coordinates) or ``names`` (a list of
            strings).
        doc: What it is, with its unit in brackets.
        lo: Lower bound (inclusive unless ``lo_open``).
        lo_open: The lower bound itself is not allowed.
        hi: Upper bound (inclusive).
        choices: Allowed strings.
        even: An integer that must be even.
        nullable: ``null`` is allowed.
        inf: ``inf`` is allowed (a cap that can be switched off); other numbers are finite.
    """
    meta = {"kind": kind, "doc": doc, "lo": lo, "lo_open": lo_open, "hi": hi,
            "choices": choices, "even": even, "nullable": nullable, "inf": inf}
    if isinstance(default, list):
        default = tuple(default)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class RegionParams:
    """Joint-space singular regions and their potential, eqs. (9)–(12), (15), (27)."""

    b_external: float = param(math.pi / 12, "float", "radius b_E of external regions [rad]", lo=0,
                           lo_open=True)
    b_internal: float = param(math.pi / 12, "float", "radius b_I of internal regions [rad]", lo=0,
                           lo_open=True)
    N: int = param(2, "int", "even order N >= 2 of the potentials", lo=2, even=True)
    alpha_s: float = param(2.0, "float", "alpha_s of eq. (15) [-] (paper: 0.25)", lo=0,
                        lo_open=True)
    normalized: bool = param(True, "bool",
                             "f = b²/d² − 1 (true) or the paper's 1/d² − 1/b² (false)")
    push_max: float = param(6.0, "float", "cap on each region's push |Δε_q| [rad/s] (inf: none)",
                         lo=0, lo_open=True, inf=True)
    push_stiffness: float = param(1.0, "float", "largest stiffness of a region's push where it "
                                  "starts (N = 2: 4 α_s c s²/r², the slope of |Δε_q| in the "
                                  "distance into the region), as a multiple of the velocity "
                                  "loop's bandwidth κ (K2 = κ M̂): the coefficient c is capped "
                                  "so that the cascade push → velocity loop keeps a damping "
                                  "ratio ½√(κ/k) of at least ½ / √multiple where the arm rests "
                                  "against a region (a stiffer push bounces the arm off the "
                                  "region's edge at the loop rate) [-] (inf: no cap)", lo=0,
                                  lo_open=True, inf=True)
    push_margin: float = param(0.05, "float", "the push acts out to (1 + margin)·b, so that an arm "
                            "pulled towards a target inside a region settles outside it rather "
                            "than on its boundary [-]", lo=0, hi=2.0)
    side_band: float = param(0.01, "float", "closer than ρ = side_band to a singular set the push "
                          "keeps the side it pointed to at the previous sample, so that "
                          "measurement noise (ρ ≈ 4e-4 for 1e-4 rad on the Panda) cannot flip it "
                          "at the set (0: always re-read) [-]",
                          lo=0, hi=1.0)
    pull_yields: bool = param(True, "bool", "inside a singular region the task pull loses its "
                              "part that would drive the arm further in, so the push leaves at "
                              "once (non-redundant arms; false: the paper's sum of both)")
    pass_through: str = param("inside", "str", "regions whose push yields while the desired "
                              "posture q_d is in them, so the arm follows the reference through "
                              "the set on the damped resolved rate instead of being held out: "
                              "inside (sets that bound no workspace, such as a wrist's, or bound "
                              "it from inside, such as a folded elbow: every set but the outer "
                              "boundary, where the reference asks for a reach no arm has), "
                              "interior (the sets that bound no workspace only), none",
                              choices=("inside", "interior", "none"))
    pass_band: float = param(0.5, "float", "pass_through: the push is off while ρ(q_d) < 1 and "
                             "whole from ρ(q_d) = 1 + pass_band, smoothly between [-]",
                             lo=0, lo_open=True)
    tuning: str = param("region", "str", "fuzzy tuning of beta/eta: off, tables (Tables I/II on "
                     "q_j and its rate), region (normalised distance and approach rate)",
                     choices=("off", "tables", "region"))
    joint_limits: bool = param(True, "bool", "push the arm away from its joint limits like "
                               "from a singular set (a band of width limit_band at each "
                               "finite limit)")
    limit_band: float = param(0.1, "float", "width of the band at a joint limit where the push "
                              "acts [rad or m]", lo=0, lo_open=True)
    limit_coefficient: float = param(1.0, "float", "coefficient of a joint limit's barrier [-]",
                                     lo=0, lo_open=True)
    tuning_band: Any = param([1.0, 1.05], "pair", "region tuning: the band of ρ (in units of "
                             "the radius b) that the tuner's distance sets span, at the set "
                             "(0) to far (1): [0, 1 + push_margin] spreads them over the whole "
                             "region; the default, around the boundary, is where the push and "
                             "the pull meet")
    beta: float = param(10.0, "float", "beta when tuning is off [-]", lo=0, lo_open=True)
    eta: float = param(10.0, "float", "eta when tuning is off [-]", lo=0, lo_open=True)
    beta_max: float = param(10.0, "float", "largest beta/eta of the fuzzy tuner [-]", lo=0,
                         lo_open=True)
    rate_scale: float = param(1.0, "float", "approach rate that counts as high [rad/s]", lo=0,
                           lo_open=True)


@dataclass(frozen=True)
class TaskSpaceParams:
    """Task-space potentials, eqs. (16)–(22), (28)–(30)."""

    alpha_x: float = param(20.0, "float", "alpha_x of eq. (22) [-] (paper: 0.2)", lo=0,
                        lo_open=True)
    radius: float | None = param(None, "float", "tracking-region radius x_b − x_d [m] (null: "
                                 "1.6 × the robot's reach, so that the pull's rate is the same "
                                 "on a hand and on a UR10)", lo=0, lo_open=True, nullable=True)
    Ne: int = param(2, "int", "even order of the tracking-region function (16)", lo=2, even=True)
    pull_max: float = param(3.0, "float", "cap on the joint-space task pull |Jᵀ Δε_x| [rad/s] "
                         "(inf: none): a large error must not ask for a runaway speed", lo=0,
                         lo_open=True, inf=True)
    pull_stiffness: float = param(2.0, "float", "largest joint-space stiffness of the task pull "
                                  "(Ne = 2: (2 α_x k_p / r²) σ_max(J)², the tracking "
                                  "potential's gain at Δx = 0 through JᵀJ), as a multiple of "
                                  "the velocity loop's bandwidth along its stiffest direction "
                                  "(κ for K2 = κ M̂): beyond it the pull is scaled down at that "
                                  "sample, so that the cascade pull → velocity loop keeps a "
                                  "damping ratio of at least ½ / √multiple, 0.35 by default "
                                  "(on TIAGo the pull reached 7 κ and the noise rang a 21 Hz "
                                  "wrist mode; 1 costs the exoskeleton 14 % of its RMSE) [-] "
                                  "(inf: no cap)", lo=0, lo_open=True, inf=True)
    k_p: float = param(10.0, "float", "k_p when its tuning is off [-]", lo=0, lo_open=True)
    k_x: float = param(10.0, "float", "k_x when its tuning is off [-]", lo=0, lo_open=True)
    tune_kp: bool = param(True, "bool", "fuzzy tuning of k_p (designed table)")
    tune_kx: bool = param(True, "bool", "fuzzy tuning of k_x (designed table)")
    internal_margin: float = param(0.03, "float", "radius a of an internal task region beyond the "
                                "set's image [m]", lo=0)
    transition: float = param(0.04, "float", "width a_r − a of the transition region [m]", lo=0,
                           lo_open=True)
    Ni: int = param(2, "int", "even order of the internal-region functions (18)–(19)", lo=2,
                 even=True)
    internal_regions: bool = param(True, "bool", "use task-space regions of internal sets")
    printed: bool = param(False, "bool", "use (22) and (29) exactly as printed")


@dataclass(frozen=True)
class AFRBCParams:
    """The adaptive fuzzy-region-based controller, eqs. (33), (42), (43)."""

    K2: Any = param(None, "vector", "gain K2 of (42) [N·m·s/rad], one value or one per joint "
                 "(paper: [1.5, 1.2]; null: the inertia-weighted K2(q) = K2_bandwidth · M̂(q))",
                 lo=0, nullable=True)
    K2_bandwidth: float = param(40.0, "float", "κ of K2(q) = κ M̂(q) when K2 is null [1/s]", lo=0,
                             lo_open=True)
    potential_weight: float | None = param(None, "float", "weight w of the potentials in V and "
                                           "of −wA1 in the torque [N·m·s/rad] (null: "
                                           "min(1, min_j M̂_jj(q_home) / 5 ms), so that the "
                                           "push and pull drive no joint faster than the "
                                           "sampling allows)", lo=0, lo_open=True,
                                           nullable=True)
    Lambda: Any = param(None, "vector", "robust gain Λ = diag(w_M) of (42) [N·m] (null: 0 with "
                     "the inertia-weighted K2, else half of K2 times the boundary layer, "
                     "0.05 rad/s where it is derived)", lo=0, nullable=True)
    boundary_layer: float | None = param(None, "float", "boundary layer φ of Λ sat(z2/φ) "
                                         "[rad/s] (0: the paper's sgn; null: derived at every "
                                         "sample from what the sampled loop holds, see "
                                         "loop_gain and velocity_noise)", lo=0, nullable=True)
    loop_gain: float = param(1.0, "float", "derived boundary layer: the largest per-sample "
                             "gain h·λ_max(M̂⁻¹(K2 + Λ/φ)) of the velocity loop inside the "
                             "layer [-]: 1 removes a velocity error in one sample without "
                             "overshoot, 2 is the sampled loop's stability edge", lo=0,
                             lo_open=True, hi=2.0)
    velocity_noise: float = param(1e-3, "float", "derived boundary layer: the std of the "
                                  "measured q̇ [rad/s]; φ is at least 3 × what the measurement "
                                  "filter leaves of it, so noise does not switch the term "
                                  "(0: no floor)", lo=0)
    gamma: Any = param(None, "vector", "adaptation gain Γ of (43), one value or one per joint [-] "
                    "(paper: 0.1; null: Γ_j = gamma_inertia · M̂_jj(q_home))", lo=0,
                    nullable=True)
    gamma_inertia: float = param(200.0, "float", "Γ_j per unit of joint inertia when gamma is null "
                              "[1/(kg·m²)]: one Γ for every joint adapts a light wrist hundreds "
                              "of times faster than a shoulder", lo=0)
    leakage: float = param(0.0, "float", "σ-modification of (43): dΘ̂/dt = −Γ(ξ z2 + σ Θ̂), "
                        "σ [rad/(s·N·m)] (0: the paper's law, V̇ ≤ 0; > 0: Θ̂ settles faster "
                        "and stays bounded without the box, at a bias toward 0, V̇ ≤ 0 only "
                        "outside a ball)", lo=0)
    theta_max: float | None = param(None, "float", "bound on every |Θ̂ entry| [N·m] (inf: "
                                    "unprotected; null: half of each joint's torque limit, "
                                    "which bounds that joint's fuzzy residual Θ̂ᵀξ as ξ sums to "
                                    "1)", lo=0, lo_open=True, inf=True, nullable=True)
    alpha1: str = param("resolved", "str", "virtual control: min_norm (eq. 33 read as the "
                     "minimum-norm solution), simple (q̇_d − A1), projected (closest to q̇_d), "
                     "resolved (closest to the damped resolved rate J#ẋ_d)",
                     choices=("min_norm", "simple", "projected", "resolved"))
    ff_sigma_threshold: float = param(0.05, "float", "resolved: σ_min below which J# is damped [m]",
                                   lo=0, lo_open=True)
    ff_lambda_max: float = param(0.05, "float", "resolved: largest damping of J# [m]", lo=0)
    error_rate: float = param(5.0, "float", "resolved: rate λ_e at which the task error is "
                              "closed at the velocity level, v0 = J#(ẋ_d − λ_e Δx) [1/s] (0: the "
                              "pull alone corrects it)", lo=0)
    alpha1_eps: float = param(0.1, "float", "regularisation ε of (33) [(rad/s)²]: the correction "
                           "is damped where |A1| < √ε, where it is ill-conditioned", lo=0,
                           lo_open=True)
    feedforward: str = param("nominal_fuzzy", "str", "fuzzy (the paper's approximator alone), "
                          "nominal_fuzzy (Pinocchio's nominal model + fuzzy residual), nominal",
                          choices=("fuzzy", "nominal_fuzzy", "nominal"))
    approximator: str = param("per_joint", "str", "full (one basis over all inputs, p^m rules) or "
                           "per_joint (one basis per joint over its own inputs)",
                           choices=("full", "per_joint"))
    inputs: str = param("q", "str", "approximator inputs: q or q_dq", choices=("q", "q_dq"))
    sets: int = param(6, "int", "Gaussian sets per approximator input", lo=2, hi=100)
    q_range: Any = param(None, "pair", "[lo, hi] of the q sets [rad] (null: the trajectory's span "
                      "± 0.3 rad)", nullable=True)
    dq_range: Any = param([-1.0, 1.0], "pair", "[lo, hi] of the q̇ sets [rad/s]")
    basis_sigma: float | None = param(None, "float", "Gaussian width of the sets (null: spacing)",
                                   lo=0, lo_open=True, nullable=True)
    alpha_dot: str = param("reference", "str", "α̇1 for the nominal feedforward: filtered "
                        "(differentiated α1, low-passed) or reference (q̈_d)",
                        choices=("filtered", "reference"))
    alpha_dot_filter: float = param(0.01, "float", "time constant of the α̇1 filter [s]", lo=0)
    velocity_filter: float = param(0.005, "float", "measurement filter: time constant τ_v of "
                                   "the low-pass on the measured q̇ [s] (0: none)", lo=0,
                                   hi=1.0)
    position_bandwidth: float = param(15.0, "float", "measurement filter: rate ω_q at which q̂ "
                                      "is pulled to the measured q [1/s] (inf: the measured q "
                                      "as is)", lo=0, lo_open=True, inf=True)
    measurement_delay: int = param(0, "int", "measurement filter: how many control samples old "
                                   "each measurement is when it arrives (the integrator's "
                                   "known latency; the simulator's is plant.delay) [samples]: "
                                   "the filter predicts the present state from it with the "
                                   "model and the torques sent since (needs velocity_filter "
                                   "> 0)", lo=0, hi=1000)
    torque_budget: bool = param(True, "bool", "scale the push and pull (A1) so that the "
                                "command, τ = c0 − (I + K2)A1 with c0 the damping and the "
                                "feedforward (Ĝ + Θ̂ᵀξ …), stays within the torque limits less "
                                "the reserve")
    torque_reserve: float = param(0.2, "float", "share of each torque limit kept out of the "
                                  "push and pull's budget, for damping and disturbances [-]",
                                  lo=0, hi=0.9)
    torque_guard: bool = param(True, "bool", "scale the corrective torque (direction kept) "
                               "whenever the command would exceed a torque limit; around "
                               "Ĝ + Θ̂ᵀξ, or around Ĝ on a joint whose Ĝ + Θ̂ᵀξ the limit "
                               "cannot hold")
    tuning_filter: float = param(0.02, "float", "time constant of a low-pass on the tuned β/η, "
                              "k_p, k_x [s] (0: none). They depend on velocities, so unfiltered "
                              "they close a fast, high-gain velocity loop that chatters at 1 kHz",
                              lo=0)
    external_push: str = param("null_space", "str", "redundant robots: the push of an external "
                            "region acts in the task's null space like the internal regions' "
                            "(null_space), or in the full joint space (full: it may then move "
                            "the tool, giving up some tracking). The one region of a robot's "
                            "coupled sets counts as external if any of them is",
                            choices=("null_space", "full"))
    posture_gain: float = param(2.0, "float", "null-space posture gain of redundant robots [1/s]",
                             lo=0)
    null_damping: float = param(0.01, "float", "damping of the null-space projector [m]", lo=0,
                             lo_open=True)


@dataclass(frozen=True)
class DLSParams:
    """Task-space computed torque with a (damped) inverse Jacobian: dls and pinv baselines."""

    kp: float = param(100.0, "float", "task stiffness per unit mass [1/s²]", lo=0)
    kd: float = param(20.0, "float", "task damping per unit mass [1/s]", lo=0)
    sigma_threshold: float = param(0.05, "float", "σ_min below which damping starts [m] "
                                "(Nakamura/Chiaverini variable damping)", lo=0, lo_open=True)
    lambda_max: float = param(0.05, "float", "largest damping λ [m]", lo=0)
    posture_gain: float = param(10.0, "float", "null-space posture stiffness [1/s²]", lo=0)
    joint_damping: float = param(5.0, "float", "null-space joint damping [1/s]", lo=0)


@dataclass(frozen=True)
class TransposeParams:
    """Jacobian-transpose PD with gravity compensation."""

    kp: float = param(2000.0, "float", "task stiffness [N/m]", lo=0)
    kd: float = param(60.0, "float", "task damping [N·s/m]", lo=0)
    joint_damping: float = param(1.0, "float", "joint damping [N·m·s/rad]", lo=0)


@dataclass(frozen=True)
class ServoParams:
    """Resolved-rate control scaled by the condition number of J, as MoveIt Servo does."""

    kx: float = param(10.0, "float", "proportional gain of the task-error correction of the "
                      "commanded task velocity [1/s]", lo=0)
    kv: float = param(40.0, "float", "gain of the inner loop on the joint-velocity error "
                      "[1/s]", lo=0)
    lower_singularity_threshold: float = param(17.0, "float", "condition number of J at which "
                                               "the command starts to slow down [-] (MoveIt "
                                               "Servo: 17)", lo=1)
    hard_stop_singularity_threshold: float = param(30.0, "float", "condition number at which "
                                                   "the command stops [-] (MoveIt Servo: 30)",
                                                   lo=1)
    leaving_singularity_threshold_multiplier: float = param(
        2.0, "float", "moving away from a singularity, the slow-down spans this many times "
        "the lower-to-hard-stop interval [-] (MoveIt Servo: 2)", lo=0, lo_open=True)
    singularity_step_scale: float = param(0.01, "float", "size of the task-space probe step "
                                          "that tells towards from away [m] (MoveIt Servo: "
                                          "0.01)", lo=0, lo_open=True)
    velocity_limits: bool = param(True, "bool", "scale the joint-velocity command down so that "
                                  "no joint exceeds its URDF velocity limit (MoveIt Servo does)")
    posture_gain: float = param(0.0, "float", "redundant robots: pull of the null space towards "
                                "q_d [1/s] (MoveIt Servo: none, 0)", lo=0)


@dataclass(frozen=True)
class SafetyParams:
    """The output's safety layer of the hardware call ``Controller.step`` (not the simulator's).

    Every torque ``step`` returns is within the limits and moves at most ``torque_rate`` times
    the time since the last one. A sample that is not finite, runs back in time, comes from a
    stuck encoder, or whose torque the law cannot compute — or a period without one
    (``Controller.missed``, or a gap in t) — holds the last torque for ``hold_periods``
    periods, then brakes: τ = G(q) − D q̇ on the controller's model, until
    ``Controller.resume()``. A joint faster than ``velocity_guard`` brakes at once.
    """

    torque_rate: Any = param(None, "vector", "largest torque rate of the output [N·m/s] "
                             "(null: one torque limit per control period; inf: none)", lo=0,
                             lo_open=True, nullable=True, inf=True)
    velocity_guard: Any = param(None, "vector", "joint speed that brakes at once [rad/s] (null: "
                                "twice the URDF velocity limit; inf: none)", lo=0, lo_open=True,
                                nullable=True, inf=True)
    brake_damping: Any = param(None, "vector", "damping D of the brake τ = G(q) − D q̇ "
                               "[N·m·s/rad] (null: 10 % of the torque limit per rad/s)", lo=0,
                               nullable=True)
    hold_periods: int = param(20, "int", "invalid or missing samples the last torque is held "
                              "through before the brake [periods] (0: brake at once)", lo=0,
                              hi=1_000_000)
    stuck_samples: int = param(50, "int", "samples in a row with q unchanged to the last bit "
                               "while |q̇| > stuck_speed that make a stuck encoder (0: no "
                               "check)", lo=0)
    stuck_speed: float = param(0.05, "float", "|q̇| above which an unchanged q is suspect "
                               "[rad/s]", lo=0)
    on_invalid: str = param("hold", "str", "an invalid sample: hold (the watchdog) or raise "
                            "(InvalidMeasurement, the output untouched)",
                            choices=("hold", "raise"))


@dataclass(frozen=True)
class PlantParams:
    """What the controller does not see: friction, disturbance, sensor noise, torque limits.

    Also the plant itself (:mod:`elregion.plants`): its engine, hard joint stops, and the
    options only MuJoCo models (``mjcf``, ``integrator``, ``frictionloss``, ``damping``,
    ``gear``; null leaves the model's own).
    """

    viscous: Any = param(0.0, "vector", "viscous friction [N·m·s/rad]", lo=0)
    coulomb: Any = param(0.0, "vector", "Coulomb friction [N·m]", lo=0)
    coulomb_speed: float = param(0.01, "float", "speed of the smooth Coulomb law tanh(q̇/v) "
                              "[rad/s]", lo=0, lo_open=True)
    tau_ext: Any = param(0.0, "vector", "external torque τ_e [N·m], constant", nullable=False)
    tau_ext_window: Any = param(None, "pair", "[t0, t1] when τ_e acts [s] (null: always)",
                             nullable=True)
    noise_q: float = param(0.0, "float", "std of position noise [rad]", lo=0)
    noise_dq: float = param(0.0, "float", "std of velocity noise [rad/s]", lo=0)
    torque_limit: Any = param(None, "vector", "torque limits [N·m] (null: the URDF effort)",
                           lo=0, lo_open=True, nullable=True)
    substeps: int = param(1, "int", "RK4 steps per control period", lo=1, hi=100)
    armature: Any = param(0.0, "vector", "rotor inertia reflected to each joint [kg·m²], "
                          "added to the plant's M(q) only (Pinocchio's model.armature): the "
                          "controller's model does not know it", lo=0)
    payload: float = param(0.0, "float", "a point mass at the task frame's origin [kg], "
                           "added to the plant's model only, in both engines (on the frame's "
                           "parent body): the controller's model does not know it. With "
                           "plant.mjcf put it in the MJCF instead", lo=0)
    delay: int = param(0, "int", "measurement delay [control samples]: the controller sees "
                       "the state of that many periods ago (the initial state before that)",
                       lo=0, hi=1000)
    engine: str = param("pinocchio", "str", "what integrates the true dynamics: pinocchio "
                        "(the articulated-body algorithm) or mujoco (MuJoCo's forward dynamics, "
                        "from the same URDF; pip install 'elregion[mujoco]')",
                        choices=("pinocchio", "mujoco"))
    joint_limits: bool = param(True, "bool", "hard joint stops at the plant's position limits "
                               "(the URDF's): a step that would carry a joint past one ends on "
                               "it, and an inelastic impulse (no rebound) removes the velocity "
                               "into the stop, its reaction shared by the other joints through "
                               "M(q) (false: the plant moves through its limits)")
    mjcf: str | None = param(None, "str", "MJCF file of the plant (engine mujoco): its joints "
                             "must be the controller's, in order (null: built from the URDF)",
                             nullable=True)
    integrator: str | None = param(None, "str", "MuJoCo only: rk4 (four stages over MuJoCo's "
                                   "forward dynamics, friction at every stage) or implicitfast "
                                   "(MuJoCo's implicit step: joint damping integrated implicitly; "
                                   "friction from the step's start) (null: rk4)",
                                   choices=("rk4", "implicitfast"), nullable=True)
    frictionloss: Any = param(None, "vector", "MuJoCo only: dry joint friction [N·m], a "
                              "constraint that holds a joint still below it (null: the MJCF's, "
                              "0 when built from the URDF)", lo=0, nullable=True)
    damping: Any = param(None, "vector", "MuJoCo only: MuJoCo's joint damping [N·m·s/rad] "
                         "(implicit under implicitfast; plant.viscous is the same law applied "
                         "explicitly) (null: the MJCF's, 0 when built from the URDF)", lo=0,
                         nullable=True)
    gear: Any = param(None, "vector", "MuJoCo only: gear of each joint's motor: the joint gets "
                      "gear × the saturated torque, an actuator gain the controller does not "
                      "know [-] (null: the MJCF's, 1 when built from the URDF, whose motors' "
                      "ctrlrange are the torque limits)", lo=0, lo_open=True, nullable=True)


@dataclass(frozen=True)
class TrajectoryParams:
    """The desired trajectory: in joint space, or a task-space path.

    In joint space q_d(t), with x_d = FK(q_d) as the paper's (51); a task-space path gets its
    joint reference from elregion's inverse kinematics (:mod:`elregion.trajectories`). Task
    points are world positions [m] (x, y, z) or, for a planar arm, its two task coordinates.
    """

    kind: str = param("sinusoid", "str", "paper51 (eq. 51), sinusoid or hold (joint space); "
                      "task_line, task_circle, task_waypoints or task_hold (task space)",
                      choices=("paper51", "sinusoid", "hold", "task_line", "task_circle",
                               "task_waypoints", "task_hold"))
    center: Any = param(None, "vector", "centre of the sinusoid [rad] (null: q_home)",
                        nullable=True)
    amplitude: Any = param(0.3, "vector", "amplitude [rad]")
    frequency: Any = param(0.1, "vector", "frequency [Hz] of each joint's sinusoid, or the "
                           "circle's revolutions per second (one value)", lo=0)
    phase: Any = param(0.0, "vector", "phase [rad]")
    radius: float = param(0.05, "float", "task_circle: radius [m]", lo=0, lo_open=True)
    task_center: Any = param(None, "point", "task_circle: centre [m] (null: the circle through "
                             "the tool's start position, centred towards the robot's base)",
                             nullable=True)
    normal: Any = param(None, "point", "task_circle: normal of its plane (x, y, z) (null: the "
                        "plane of a planar arm, else horizontal)", nullable=True)
    ramp: float | None = param(None, "float", "task_circle: time over which its rate rises from "
                               "rest and falls back to rest [s] (null: half a revolution, at "
                               "most a quarter of the run)", lo=0, lo_open=True, nullable=True)
    end: Any = param(None, "point", "task_line: end position [m]; task_hold: the position held "
                     "(null: the tool's start position)", nullable=True)
    offset: Any = param(None, "point", "task_line: end position relative to the tool's start "
                        "[m] (instead of end)", nullable=True)
    move_time: float | None = param(None, "float", "task_line: time of the move [s] (null: the "
                                    "whole run)", lo=0, lo_open=True, nullable=True)
    file: str | None = param(None, "str", "task_waypoints: CSV of timed waypoints t, x, y, z "
                             "[, qw, qx, qy, qz] (s, m; relative paths: to the config file)",
                             nullable=True)
    ik_dt: float | None = param(None, "float", "task paths: spacing of the grid the inverse "
                                "kinematics is solved on [s] (null: the run's dt)", lo=0,
                                lo_open=True, nullable=True)
    ik_damping: float = param(0.02, "float", "task paths: damping of the inverse kinematics "
                              "at a singular configuration [m]", lo=0)
    ik_band: float = param(0.04, "float", "task paths: σ_min(J) below which the inverse "
                           "kinematics is damped [m/rad]", lo=0, lo_open=True)


@dataclass(frozen=True)
class SingularityParams:
    """Discovery of the singular sets."""

    measure: str | None = param(None, "str", "abs_det, sigma_min or manipulability (null: auto)",
                             choices=("abs_det", "sigma_min", "manipulability"), nullable=True)
    samples: int | None = param(None, "int", "random starts (null: 48 per joint)", lo=1,
                                hi=MAX_DISCOVERY_SAMPLES, nullable=True)
    seed: int = param(0, "int", "seed of the starts", lo=0)



def per_joint(value: Any, n: int, name: str) -> Any:
    """One value, or one per joint, as an array of shape (n,).

    Raises:
        InvalidParameter: ``value`` has neither one nor n entries.
    """
    import numpy as np

    from elregion.exceptions import InvalidParameter

    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size == 1:
        arr = np.full(n, float(arr[0]))
    if arr.shape != (n,):
        raise InvalidParameter(name, arr.tolist(), f"one value or {n} values (one per joint)")
    return arr



def field_meta(f: dataclasses.Field) -> dict[str, Any]:
    """The checks of a parameter field: its :func:`param` metadata, or inferred from its default.

    A field without metadata (a user's plain dataclass) is typed by its default: bool, int,
    float, str; a tuple or list is a vector of numbers; None is a nullable number.
    """
    if "kind" in f.metadata:
        return dict(f.metadata)
    default = f.default
    if default is dataclasses.MISSING and f.default_factory is not dataclasses.MISSING:
        default = f.default_factory()
    kind, nullable = "float", False
    if isinstance(default, bool):
        kind = "bool"
    elif isinstance(default, int):
        kind = "int"
    elif isinstance(default, str):
        kind = "str"
    elif isinstance(default, (tuple, list)):
        kind = "vector"
    elif default is None:
        nullable = True
    return {"kind": kind, "doc": f.name, "lo": None, "lo_open": False, "hi": None,
            "choices": None, "even": False, "nullable": nullable, "inf": False}


@dataclass(frozen=True)
class RegionTunedParams:
    """The ``region_tuned`` baseline: the grid its fixed coefficients are tuned over.

    Lists of values are written as text, separated by colons (``"0.3:1:3:10"``, the CLI's
    vector syntax) or commas: ``--set region_tuned.k_p=1:3:10``. Every setting of the grid is
    one ``region`` run of the scenario as it is (same duration, noise seed, model error).
    """

    beta: str = param("0.3:1:3:10", "str", "values of beta = eta, the fixed push coefficients "
                      "of the external and internal joint-space regions [-] (the fuzzy tuner's "
                      "range is 1-10)")
    k_p: str = param("1:2:3:5:10", "str", "values of the fixed k_p of the tracking region [-] "
                     "(fuzzy range 1-10)")
    k_x: str = param("1:3:10", "str", "values of the fixed k_x of the internal task regions [-]; "
                     "searched only on robots that have such regions")
    k_x_search: str = param("line", "str", "line: the beta x k_p grid at the first k_x value, "
                            "then the other k_x values at the best (beta, k_p) by RMSE; grid: "
                            "the full beta x k_p x k_x product", choices=("line", "grid"))
    search: str = param("extend", "str", "extend: after the grid, a pattern search over log beta "
                        "and log k_p from its best setting, past the grid's edges, until no "
                        "neighbour is better (or a bound or max_runs stops it); grid: the grid "
                        "alone", choices=("extend", "grid"))
    beta_bounds: Any = param([0.01, 100.0], "pair", "[lo, hi] of beta = eta the search may "
                             "reach [-]", lo=0, lo_open=True)
    k_p_bounds: Any = param([0.1, 100.0], "pair", "[lo, hi] of k_p the search may reach [-]",
                            lo=0, lo_open=True)
    max_runs: int = param(60, "int", "runs of the scenario one tuning may make, the grid's "
                          "included (the grid always runs whole)", lo=1, hi=500)
    resolution: float = param(1.1, "float", "the search refines its steps until neighbouring "
                              "values differ by at most this factor [-]", lo=1.0, lo_open=True,
                              hi=10.0)
    keep_out: bool = param(True, "bool", "a setting is eligible only if its run enters the "
                           "singular regions no more often than the grid's best at that, and "
                           "ends outside them if any grid run does: region's job is to keep "
                           "the arm out of them")
    rmse_tolerance: float = param(0.02, "float", "the effort-best setting is the least effort "
                                  "beyond gravity over the metrics' window among settings with "
                                  "RMSE <= best RMSE x (1 + tolerance) [-]", lo=0, hi=1.0)
    select: str = param("rmse", "str", "the setting the controller runs: rmse (the best RMSE) "
                        "or effort (the effort-best at equal-or-better RMSE, within the "
                        "tolerance)", choices=("rmse", "effort"))
    workers: int = param(1, "int", "Dask worker processes for the grid runs (1: in this "
                         "process, unless a scheduler is given)", lo=1, hi=256)
    scheduler: str | None = param(None, "str", "address of an existing Dask scheduler "
                                  "(tcp://host:port) to run the grid on", nullable=True)
