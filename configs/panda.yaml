# Franka Panda (example-robot-data, 7 DoF, redundant for a position task) reaching to the edge
# of its workspace, where the arm stretches (joint 4 towards its upper limit).
#
#   elregion simulate --config configs/panda.yaml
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
  b_external: 0.2617993877991494
  b_internal: 0.2617993877991494
task_space:
  alpha_x: 20.0
  radius: 1.5
afrbc:
  K2: null
  Lambda: null
  alpha1: resolved
  posture_gain: 2.0
presets:
  default:
    extends: reach
  reach:
    trajectory:
      kind: sinusoid
      center: [0.0, 0.1, 0.0, -1.25, 0.0, 2.4, 0.785]
      amplitude: [0.5, 0.25, 0.3, 0.83, 0.3, 0.557, 0.3]
      frequency: [0.1, 0.1, 0.1, 0.15, 0.1, 0.15, 0.1]
      phase: [0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0, -1.5707963267948966, 0.0]
