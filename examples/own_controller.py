"""
# Your own controller

A controller of your own is a class with a pure `compute`; registered, it is selectable
wherever a controller is named, with its parameters as a scenario section. Here a joint-space
PD with gravity compensation, run beside AFRBC on the reference case: it tracks the joints well,
but nothing keeps it out of the singular region the desired path runs into.
"""

from dataclasses import dataclass

import matplotlib.pyplot as plt

import elregion
from elregion.controllers import Controller, Output


@dataclass(frozen=True)
class JointPDParams:
    """The section ``joint_pd`` of a scenario."""

    kp: float = 300.0  # [N·m/rad]
    kd: float = 30.0  # [N·m·s/rad]


class JointPD(Controller):
    """Joint-space PD on q_d(t) plus the model's gravity; it keeps no state."""

    def compute(self, t, q, dq, state, ref=None):
        """The torque [N·m] at a measured state; pure."""
        ref = self.reference(t) if ref is None else ref
        p = self.params
        tau = self.model.gravity(q) + p.kp * (ref.q_d - q) + p.kd * (ref.dq_d - dq)
        return Output(self.saturate(tau), tau)


def make_joint_pd(ctx):
    """The factory the registry calls: the model, regions, torque limits, the section."""
    ctrl = JointPD(ctx.model, ctx.torque_limit)
    ctrl.params = ctx.params
    return ctrl


elregion.register_controller("joint_pd", make_joint_pd, params=JointPDParams)

# %%
# ## Beside AFRBC
#
# `joint_pd.kp` is a scenario key now, like any built-in one (`--set joint_pd.kp=400`).

scenario, preset = elregion.load_scenario("exo2dof", "default")
runs = {}
for name, extra in (("joint_pd", {"joint_pd.kp": 400.0}), ("afrbc", {})):
    s = elregion.apply_overrides(scenario, {"controller": name, "duration": 10.0, **extra})
    runs[name] = elregion.simulate(elregion.build(s, preset))
    m = runs[name].metrics()
    print(f"{name:9s} RMSE after 5 s {m['task_rmse_m'] * 1e3:5.2f} mm, "
          f"time in the singular region {m['time_in_singular_region_s']:.2f} s")

fig, ax = plt.subplots(figsize=(8, 3.5))
b = float(runs["afrbc"].region_radii[0])
ax.axhspan(-b, b, color="#d62728", alpha=0.15, lw=0, label="singular region of q2 = 0")
ax.plot(runs["afrbc"].t, runs["afrbc"].q_d[:, 1], "k--", lw=1, label="desired q2")
for name, r in runs.items():
    ax.plot(r.t, r.q[:, 1], lw=1.2, label=name)
ax.set(xlabel="t [s]", ylabel="elbow q2 [rad]", title="the elbow, with each controller")
ax.legend(fontsize=8, ncols=2)
fig.tight_layout()
plt.show()
