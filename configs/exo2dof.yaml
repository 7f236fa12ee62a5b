# The paper's 2-DoF exoskeleton (robots/exo2dof): the reference case of elregion.
#
#   elregion simulate                                  # the `default` preset below
#   elregion simulate --preset paper                   # the equations and gains as printed
#   elregion compare --controllers afrbc,region,dls,pinv,transpose
#
# Units: rad, m, s, N·m. The top level is the scenario every preset starts from; a preset
# overrides parts of it. See elregion/scenario/config.py for every key, its unit and its range.

robot: exo2dof
duration: 20.0            # [s]: 2.5 periods (7.85 s) of the trajectory (51)
dt: 0.001                 # [s], 1 kHz control, RK4 plant
q0: [-0.5, 0.05]          # [rad]: start inside the external singular region (q2 = 0)
seed: 0
mass_error: 0.2           # the controller's model is 20 % too heavy
trajectory:
  kind: paper51           # eq. (51): q1 = 0.5 sin(0.8t + 3π/2), q2 = q1 + 0.5
plant:
  viscous: 0.05           # [N·m·s/rad]
  coulomb: 0.1            # [N·m]
  noise_q: 1.0e-4         # [rad], std of the encoder noise
  noise_dq: 1.0e-3        # [rad/s], std of the velocity noise

presets:
  # What works on the reference arm, with every deviation from the printed paper named:
  default:
    controller: afrbc
    regions:
      b_external: 0.2617993877991494   # π/12 as in the paper
      b_internal: 0.2617993877991494   # π/12 as in the paper
      N: 2
      normalized: true     # f = b²/d² − 1 instead of 1/d² − 1/b²: same region, push 1/b² smaller
      alpha_s: 2.0         # paper 0.25; with the normalised f and the cap below, a firm push
      push_max: 4.0        # [rad/s] cap on the push (the raw gradient grows like d⁻⁵): leaves
                           # the start region in 66 ms, commanding at most ≈ 45 N·m
      push_margin: 0.05    # the push reaches 1.05 b, so the arm settles outside the region
      tuning: region       # β/η from normalised distance and approach rate (Tables I/II's
                           # semantics; the printed q2 sets are too coarse inside a 0.26 rad region)
    task_space:
      alpha_x: 20.0        # paper 0.2: the Jᵀ pull is weak along the radial direction near q2 = 0
      radius: 1.0          # [m] tracking region x_b − x_d: covers the workspace (paper: unstated)
      pull_max: 3.0        # [rad/s] cap on |Jᵀ Δε_x|: a large error must not ask for a runaway speed
      printed: false       # (29) with min and its minus sign; (22) with normalised gates
    afrbc:
      K2: [20.0, 10.0]     # [N·m·s/rad], paper [1.5, 1.2]: too soft to follow the push
      Lambda: 1.0          # [N·m], w_M of (41) (paper: unstated)
      boundary_layer: null # [rad/s]: sat(z2/φ) instead of sgn(z2), which chatters; φ derived
                           # at every sample from what the 1 kHz loop holds (afrbc.loop_gain;
                           # 0.05 rad/s fixed made a 20 % light model ring at the loop rate)
      gamma: 100.0         # paper 0.1: Θ̂ must learn the 20 % gravity error within seconds
      theta_max: null      # [N·m] box projection of Θ̂: half of each torque limit (20 N·m)
      alpha1: resolved     # (33) read as the minimum-norm correction that makes A1ᵀv = s (the
                           # Lyapunov design), applied to the damped resolved rate J#ẋ_d: on the
                           # trajectory v = J#ẋ_d, where the bare minimum-norm reading gives 0
      alpha1_eps: 0.1      # [(rad/s)²]: damps the correction where |A1| < 0.3 rad/s, where
                           # it is ill-conditioned (with 1e-3 a UR5 wrist chatters at 1 kHz)
      feedforward: nominal_fuzzy   # Pinocchio's (wrong) model + a fuzzy residual on q
      approximator: per_joint      # one 6-set basis per joint instead of 6^(2n) rules
      inputs: q
      sets: 6
      alpha_dot: reference         # α̇1 of (41) taken as q̈_d (paper: unstated); differencing
                                   # α1 turns every switch of the push into a torque spike
      tuning_filter: 0.02          # [s] low-pass of the tuned β/η, k_p, k_x: they depend on
                                   # velocities and otherwise close a fast, chattering loop

  # The printed equations and gains (b_E = b_I = π/12, N = 2, α_s = 0.25, α_x = 0.2, Γ = 0.1,
  # K2 = [1.5, 1.2], Tables I/II on q2), so that their failure is visible. Only what cannot be
  # run as printed is read: (33) as the minimum-norm solution (with a tiny ε), the Gaussian
  # membership with its square. The 1296-rule approximator on (q, q̇) of Sec. V.
  # Two independent failures (docs/concepts/law.md, "The paper preset"): a 2.3e7 N·m spike at the start
  # from the raw barrier gradient, and a 242 mm tracking error that stays when the spike is
  # removed (--set regions.push_max=21, or --q0=-0.5,0.72 outside the region: 241.8 mm) and
  # that no single one of the default preset's changes fixes alone.
  paper:
    controller: afrbc
    regions:
      b_external: 0.2617993877991494
      b_internal: 0.2617993877991494
      N: 2
      normalized: false    # eqs. (9)/(10): f = 1/d² − 1/b²
      alpha_s: 0.25
      push_max: .inf       # no cap
      push_stiffness: .inf # no cap on the push's stiffness either
      push_margin: 0.0
      tuning: tables       # Tables I and II on (q2, q̇2)
      pull_yields: false   # the plain sum of push and pull, as printed
    task_space:
      alpha_x: 0.2
      radius: 0.1          # [m] (unstated in the paper)
      pull_max: .inf       # no cap
      pull_stiffness: .inf # no cap on the pull's stiffness either
      printed: true        # (29) with max, (22) with the raw product
    afrbc:
      K2: [1.5, 1.2]
      Lambda: 0.5          # [N·m] (unstated in the paper)
      boundary_layer: 0.0  # sgn(z2), as printed
      gamma: 0.1
      theta_max: .inf      # no protection
      alpha1: min_norm
      alpha1_eps: 1.0e-9
      feedforward: fuzzy   # the approximator alone
      approximator: full
      inputs: q_dq         # 6 sets on each of q1, q2, q̇1, q̇2: 1296 rules
      sets: 6
      q_range: [-1.0, 1.0]
      dq_range: [-1.0, 1.0]
      basis_sigma: 0.2617993877991494   # π/12, Sec. V
      # None of what a real loop adds: the raw measurements, no velocity-level error loop,
      # no torque budget or guard.
      velocity_filter: 0.0
      position_bandwidth: .inf
      error_rate: 0.0
      torque_budget: false
      torque_guard: false

  # The default controller on a perfect plant (no model error, friction or noise).
  ideal:
    extends: default
    mass_error: 0.0
    plant: {viscous: 0.0, coulomb: 0.0, noise_q: 0.0, noise_dq: 0.0}
