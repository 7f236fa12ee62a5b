"""
# An example-robot-data arm by name

Any fixed-base arm of example-robot-data loads by its name (`elregion.Robot.from_name("ur5")`,
`elregion simulate --robot ur5`). Here the UR5: the singular sets of its pose task, then its
`elbow` preset of `configs/ur5.yaml` (the position of the tool driven to the stretched elbow)
with AFRBC and with the damped least-squares baseline, 6 s each.
"""

import matplotlib.pyplot as plt
import numpy as np

import elregion

robot = elregion.Robot.from_name("ur5")  # its tool frame, a pose task for 6 joints
print(robot)
print(elregion.find_singular_sets(robot, progress=False).table())

# %%
# ## Two controllers on one scenario
#
# `load_scenario("ur5", "elbow")` is `elregion simulate --config ur5 --preset elbow`: the tool's
# position only (`task: position`), whose singular sets differ from the pose task's. The first
# build finds them; the second reuses its robot and report (no second search).

scenario, preset = elregion.load_scenario("ur5", "elbow")
runs, setup = {}, None
for controller in ("afrbc", "dls"):
    s = elregion.apply_overrides(scenario, {"controller": controller, "duration": 6.0})
    if setup is None:
        setup = elregion.build(s, preset)
        print(setup.report.table())
    else:
        setup = elregion.build(s, preset, robot=setup.robot, report=setup.report)
    runs[controller] = elregion.simulate(setup)
    m = runs[controller].metrics()
    print(f"{controller:6s} RMSE after 3 s {m['task_rmse_m'] * 1e3:6.2f} mm, "
          f"smallest sigma_min {m['min_singularity_measure']:.3f} m, "
          f"torque rate {m['torque_rate_nm_s']:.1f} N·m/s")

# %%
# ## How close each came to the singularity
#
# σ_min(J) of the tool's position Jacobian along each run: it is zero on a singular set.

fig, (ax_s, ax_e) = plt.subplots(1, 2, figsize=(10, 3.5))
for name, r in runs.items():
    ax_s.plot(r.t, r.s, label=name)
    ax_e.plot(r.t, np.linalg.norm(r.x - r.x_d, axis=1) * 1e3, label=name)
ax_s.set(xlabel="t [s]", ylabel="σ_min(J) [m]", title="singularity measure", ylim=(0, None))
ax_e.set(xlabel="t [s]", ylabel="tool position error [mm]", title="tracking error", ylim=(0, None))
for ax in (ax_s, ax_e):
    ax.legend()
fig.tight_layout()
plt.show()
