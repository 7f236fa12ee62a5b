"""
# Your own URDF

A robot elregion has never seen, from its URDF alone: a planar 3-joint arm in the vertical
plane, written here as a file. elregion loads it, finds where its Jacobian loses rank, and runs
the generic scenario (20 % mass error, sensor noise, a joint sinusoid clear of the singular
regions) on it with AFRBC.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import elregion
from elregion.simulation.metrics import run_status


def link(name: str, length: float, mass: float) -> str:
    """A slender link along +x: its mass at the middle, a rod's inertia."""
    i = mass * length**2 / 12
    return f"""
  <link name="{name}">
    <inertial>
      <origin xyz="{length / 2} 0 0"/>
      <mass value="{mass}"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/>
    </inertial>
  </link>"""


def joint(name: str, parent: str, child: str, x: float) -> str:
    """A revolute joint about -y at x along its parent (the arm moves in the x-z plane)."""
    return f"""
  <joint name="{name}" type="revolute">
    <parent link="{parent}"/><child link="{child}"/>
    <origin xyz="{x} 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-2.8" upper="2.8" effort="30" velocity="4"/>
  </joint>"""


lengths, masses = (0.30, 0.25, 0.15), (2.0, 1.5, 0.8)  # [m], [kg]
urdf = ['<?xml version="1.0"?>\n<robot name="arm3">\n  <link name="base"/>']
parent, x = "base", 0.0
for k, (length, mass) in enumerate(zip(lengths, masses), start=1):
    urdf += [link(f"link{k}", length, mass), joint(f"j{k}", parent, f"link{k}", x)]
    parent, x = f"link{k}", length
# The tool: a frame at the end of the last link.
urdf += ['\n  <link name="tool"/>', f"""
  <joint name="tool_fixed" type="fixed">
    <parent link="{parent}"/><child link="tool"/><origin xyz="{x} 0 0"/>
  </joint>\n</robot>\n"""]
folder = Path(tempfile.mkdtemp())
path = folder / "arm3.urdf"
path.write_text("".join(urdf))

# %%
# ## Load it and find its singular sets
#
# The task frame is the tool; the arm moves in a plane, so its task is the tool's position in
# that plane (2 coordinates for 3 joints: a redundant arm, whose measure is σ_min(J)).

robot = elregion.Robot.from_urdf(path, frame="tool")
print(robot)
report = elregion.find_singular_sets(robot, progress=False)
print(report.table())

# %%
# ## Run the generic scenario on it
#
# `load_scenario("generic")` is what `elregion simulate --urdf arm3.urdf` runs; the overrides
# shorten it to 10 s.

scenario, preset = elregion.load_scenario("generic")
scenario = elregion.apply_overrides(scenario, {"urdf": str(path), "frame": "tool",
                                               "duration": 10.0})
setup = elregion.build(scenario, preset, robot=robot, report=report)
result = elregion.simulate(setup)
m = result.metrics()
print(f"task RMSE after 5 s {m['task_rmse_m'] * 1e3:.2f} mm, largest |tau| "
      f"{m['max_abs_torque_nm']:.1f} N·m, time in a singular region "
      f"{m['time_in_singular_region_s']:.2f} s, status {run_status(m).status}")

# %%
# ## What it did

fig, (ax_q, ax_e) = plt.subplots(1, 2, figsize=(10, 3.5))
for j, name in enumerate(robot.joint_names):
    ax_q.plot(result.t, result.q[:, j], label=f"{name}")
    ax_q.plot(result.t, result.q_d[:, j], "k--", lw=0.8)
ax_q.set(xlabel="t [s]", ylabel="joint angle [rad]", title="joints (dashed: desired)")
ax_q.legend()
error = np.linalg.norm(result.x - result.x_d, axis=1) * 1e3
ax_e.plot(result.t, error)
ax_e.set(xlabel="t [s]", ylabel="tool position error [mm]", title="tracking error", ylim=(0, None))
fig.tight_layout()
plt.show()
