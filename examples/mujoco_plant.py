"""
# MuJoCo as the plant

The same scenario with MuJoCo integrating the true dynamics (`plant.engine: mujoco`, needs
`pip install "elregion[mujoco]"`), built from the same URDF: with identical settings it
reproduces the Pinocchio plant. Then what only MuJoCo models, dry joint friction
(`plant.frictionloss`), which no controller's model knows: AFRBC's adaptation and the fixed
law's feedforward take it up; DLS, without integral action, does not.
"""

import matplotlib.pyplot as plt
import numpy as np

import elregion

scenario, preset = elregion.load_scenario("exo2dof", "default")
scenario = elregion.apply_overrides(scenario, {"duration": 8.0})


def run(**overrides):
    """The reference case, 8 s, with these scenario keys."""
    s = elregion.apply_overrides(scenario, overrides)
    return elregion.simulate(elregion.build(s, preset))


pinocchio = run()
mujoco = run(**{"plant.engine": "mujoco"})
gap = np.max(np.abs(pinocchio.q - mujoco.q))
print(f"largest joint difference between the two plants: {gap:.2e} rad")

# %%
# ## Dry friction the controllers do not know

runs = {}
for controller in ("afrbc", "dls"):
    r = run(**{"plant.engine": "mujoco", "plant.frictionloss": 2.0, "controller": controller})
    runs[controller] = r
    print(f"{controller:6s} with 2 N·m of dry friction: RMSE after 5 s "
          f"{r.metrics()['task_rmse_m'] * 1e3:.2f} mm")

fig, ax = plt.subplots(figsize=(8, 3.5))
ax.plot(pinocchio.t, np.linalg.norm(pinocchio.x - pinocchio.x_d, axis=1) * 1e3, color="0.6",
        lw=2, label="afrbc, Pinocchio plant, no dry friction")
for name, r in runs.items():
    ax.plot(r.t, np.linalg.norm(r.x - r.x_d, axis=1) * 1e3, lw=1,
            label=f"{name}, MuJoCo, frictionloss 2 N·m")
ax.set(xlabel="t [s]", ylabel="tool position error [mm]", ylim=(0, 60),
       title="the exoskeleton on the MuJoCo plant")
ax.legend(fontsize=8)
fig.tight_layout()
plt.show()
