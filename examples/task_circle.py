"""
# A task-space circle

A path of the tool instead of a joint trajectory: a 5 cm circle at 0.2 Hz in the horizontal
plane through the UR5's start position. elregion solves its inverse kinematics once, before the
run, checks that the reference can be followed, and tracks it.
"""

import matplotlib.pyplot as plt
import numpy as np

import elregion

scenario, preset = elregion.load_scenario("ur5", "stretch")
scenario = elregion.apply_overrides(scenario, {"duration": 8.0})
circle = elregion.TaskCircle(radius=0.05, frequency=0.2, duration=8.0)
setup = elregion.build(scenario, preset, trajectory=circle)  # the IK, solved once

check = elregion.check_reference(setup.robot, setup.trajectory, setup.report)
print(check.findings or "the reference can be followed")

result = elregion.simulate(setup)
m = result.metrics()
print(f"RMSE after 5 s: {m['task_rmse_m'] * 1e3:.2f} mm position, "
      f"{m['orientation_rmse_rad'] * 1e3:.2f} mrad orientation")

# %%
# ## The tool's path, seen from above
#
# `result.p` and `result.p_d` are the tool's actual and desired positions in the world frame
# [m]; the circle's rate ramps up from rest and back down, so the path starts and ends at rest.

fig, (ax_xy, ax_e) = plt.subplots(1, 2, figsize=(10, 4))
ax_xy.plot(result.p_d[:, 0], result.p_d[:, 1], "--", color="#2ca02c", lw=2, label="desired")
ax_xy.plot(result.p[:, 0], result.p[:, 1], color="#7b3fb5", lw=1, label="actual")
ax_xy.set(xlabel="x [m]", ylabel="y [m]", title="tool path (top view)", aspect="equal")
ax_xy.legend()
ax_e.plot(result.t, np.linalg.norm(result.p - result.p_d, axis=1) * 1e3)
ax_e.set(xlabel="t [s]", ylabel="position error [mm]", title="tracking error", ylim=(0, None))
fig.tight_layout()
plt.show()
