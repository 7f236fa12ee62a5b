# Franka Panda (example-robot-data, 7 DoF, redundant for a position task) reaching to the edge
# of its workspace, where the arm stretches (joint 4 towards its upper limit).
#
#   elregion simulate --config configs/panda.yaml                 # default = edge: starts stretched
#   elregion simulate --config configs/panda.yaml --preset reach  # reaches out from inside
#   elregion compare  --config configs/panda.yaml --controllers afrbc,dls,pinv
#
# With 7 joints and 3 task coordinates the push and a posture term act in the null space of the
# task (see elregion/controllers/afrbc.py).

robot: panda
task: position
duration: 10.0
dt: 0.001
seed: 0
mass_error: 0.2
plant:
  viscous: 0.2
  coulomb: 0.2
  noise_q: 1.0e-4
  noise_dq: 1.0e-3
regions:
  b_external: 0.2617993877991494   # π/12 [rad]
  b_internal: 0.2617993877991494
  push_max: 0.75           # [rad/s]: started on the stretched set (preset edge) the velocity
                           # loop asks for the push at once; the 6 rad/s default commands
                           # 211 N·m there (limit 87), 0.75 rad/s 54 N·m
task_space:
  alpha_x: 20.0
  radius: 1.5
afrbc:
  K2: null
  Lambda: null
  alpha1: resolved
  gamma: 100.0             # tuned with one Γ for every joint (null: Γ_j ∝ M̂_jj)
  alpha_dot_filter: 0.03   # [s]: α̇1 low-passed a little more (measurement noise at the set)
  posture_gain: 10.0       # [1/s]: near the stretched set the way out moves the tool only to
                           # second order, so it lies almost in the task's null space, where
                           # the posture term drives it
presets:
  default:
    extends: edge
  reach:
    trajectory:
      kind: sinusoid
      center: [0.0, 0.1, 0.0, -1.25, 0.0, 2.4, 0.785]
      amplitude: [0.5, 0.25, 0.3, 0.83, 0.3, 0.557, 0.3]
      frequency: [0.1, 0.1, 0.1, 0.15, 0.1, 0.15, 0.1]
      phase: [0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0]
  # The arm starts fully stretched, on the external set of the tool position (panda_joint4 =
  # -0.467, panda_joint5 = 0, panda_joint6 = 2.957: `elregion singularities --robot panda --task
  # position --json -`), draws back from the edge of its workspace and reaches out to it again
  # every 2.86 s. At the start the plain inverse sees σ_min ≈ 4e-6 m and blows up.
  edge:
    trajectory:
      kind: sinusoid
      center: [0.0, 0.0, 0.0, -1.067, 0.0, 2.3571, 0.785]
      amplitude: [0.3, 0.3, 0.3, 0.6, 0.3, 0.6, 0.3]
      frequency: [0.1, 0.1, 0.1, 0.35, 0.1, 0.35, 0.1]
      phase: [0.0, 0.0, 0.0, 1.5707963267948966, 0.0, 1.5707963267948966, 0.0]
