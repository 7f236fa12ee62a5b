# UR5 (example-robot-data, 6 DoF) driven towards its singular sets.
#
#   elregion simulate --config configs/ur5.yaml                  # default = stretch, pose task
#   elregion simulate --config configs/ur5.yaml --preset elbow    # position task, elbow to 0.1 rad
#   elregion simulate --config configs/ur5.yaml --preset elbow_pose
#   elregion simulate --config configs/ur5.yaml --preset wrist   # the wrist through q5 = 0
#   elregion compare  --config configs/ur5.yaml --controllers afrbc,dls,pinv
#
# Trajectories are joint sinusoids mapped to the task space (as the paper's (51)); the singular
# sets come from `elregion singularities --robot ur5 [--task position]`.

robot: ur5
duration: 10.0
dt: 0.001
seed: 0
mass_error: 0.2
plant:
  viscous: 0.5             # [N·m·s/rad]
  coulomb: 0.5             # [N·m]
  noise_q: 1.0e-4          # [rad]
  noise_dq: 1.0e-3         # [rad/s]
regions:
  b_external: 0.2617993877991494   # π/12 [rad]
  b_internal: 0.2617993877991494
  push_max: 2.0            # [rad/s]: enough to leave a region in well under 0.5 s with the
                           # heavy UR5 links and inside the 150 N·m effort limits
task_space:
  alpha_x: 20.0
  radius: 1.5              # [m] covers the 0.95 m reach
afrbc:
  K2: null                 # 40 1/s × diag M(q_home): light wrist joints get light gains
  Lambda: null
  alpha1: resolved
  feedforward: nominal_fuzzy
  gamma: 100.0             # tuned with one Γ for every joint (null: Γ_j ∝ M̂_jj)
  approximator: per_joint
  inputs: q

presets:
  default:
    extends: stretch
  # The full pose as the task, the elbow stretching to the outer boundary (elbow_joint = 0 at
  # t = 5 s, a singularity of the 6×6 pose Jacobian whatever the other joints do) and back.
  # The inverse-Jacobian baseline blows up here; AFRBC keeps the elbow out of its region.
  stretch:
    task: pose
    afrbc:
      alpha_dot_filter: 0.03   # [s]: α̇1 low-passed a little more at the region's edge
    trajectory:
      kind: sinusoid
      center: [0.0, -1.0, 0.55, -1.6, -1.2, 0.0]
      amplitude: [0.4, 0.2, 0.55, 0.2, 0.2, 0.3]
      frequency: [0.1, 0.1, 0.15, 0.1, 0.1, 0.1]
      phase: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  # The elbow stretches towards the outer workspace boundary (down to elbow_joint = 0.1 rad)
  # and back. For the position of tool0 the stretched elbow is singular only with the wrist
  # stretched too: the wrist holds the external set's wrist_1 = -2.276, wrist_2 = -1.368.
  elbow:
    task: position
    trajectory:
      kind: sinusoid
      center: [0.0, -1.2, 0.65, -2.276, -1.368, 0.0]
      amplitude: [0.4, 0.2, 0.55, 0.05, 0.05, 0.3]
      frequency: [0.1, 0.1, 0.15, 0.1, 0.1, 0.1]
      phase: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  # The same stretch with the full pose as the task, starting inside the elbow's external
  # region (elbow_joint = 0.1 rad), the wrist away from its singular sets.
  elbow_pose:
    task: pose
    q0: [0.0, -1.0, 0.1, -1.6, -1.2, 0.0]
    trajectory:
      kind: sinusoid
      center: [0.0, -1.0, 0.65, -1.6, -1.2, 0.0]
      amplitude: [0.4, 0.2, 0.55, 0.2, 0.2, 0.3]
      frequency: [0.1, 0.1, 0.15, 0.1, 0.1, 0.1]
      phase: [0.0, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0]
  # The wrist (wrist_2_joint) passes through 0, where joints 4 and 6 align (an interior set).
  wrist:
    task: pose
    length: 0.1            # [m]: orientation errors weigh less than in the default (0.49 m)
    q0: [0.0, -1.2, 1.3, -1.5, 0.1, 0.0]
    trajectory:
      kind: sinusoid
      center: [0.0, -1.2, 1.3, -1.5, 0.0, 0.0]
      amplitude: [0.3, 0.2, 0.3, 0.3, 0.6, 0.3]
      frequency: [0.1, 0.1, 0.1, 0.1, 0.12, 0.1]
      phase: [0.0, 0.0, 0.0, 0.0, 0.1667, 0.0]
