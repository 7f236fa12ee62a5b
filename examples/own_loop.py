"""
# Your own loop with `step`, hardware style

On a real arm the loop is yours: read the encoders, call `Controller.step`, send the torque,
once per period. Here the "arm" is the simulated plant of the reference case
(`setup.plant.step`, the URDF's dynamics with friction) and the encoders add their noise; at
t = 2 s the sensor drops out for 150 ms. The controller's safety layer holds the last torque for
20 periods, then brakes on gravity compensation until the loop calls `resume()`.
"""

import matplotlib.pyplot as plt
import numpy as np

import elregion

scenario, preset = elregion.load_scenario("exo2dof", "default")
scenario = elregion.apply_overrides(scenario, {"duration": 4.0, "q0": [0.0, 1.0],
                                               "trajectory.kind": "sinusoid",
                                               "trajectory.center": [0.0, 1.0],
                                               "trajectory.amplitude": [0.4, 0.3],
                                               "trajectory.frequency": [0.25, 0.3]})
setup = elregion.build(scenario, preset)
ctrl, arm = setup.controller, setup.plant  # the controller and the "hardware"
dt, n = scenario.dt, setup.robot.n
rng = np.random.default_rng(1)


def read_encoders(t: float, q: np.ndarray, dq: np.ndarray):
    """The measured state, or None while the sensor is out (2.00 s to 2.15 s)."""
    if 2.0 <= t < 2.15:
        return None
    return q + rng.normal(0, 1e-4, n), dq + rng.normal(0, 1e-3, n)  # [rad], [rad/s]


# %%
# ## The loop
#
# `step` advances the controller's state by the time since its last call, computes the torque
# and passes it through the safety layer; `missed(t)` answers a period without a sample. After a
# brake the loop resumes once the sensor is back.

q, dq = setup.q0.copy(), setup.dq0.copy()
log = {"t": [], "tau": [], "mode": [], "q": [], "q_d": []}
for k in range(int(round(scenario.duration / dt))):
    t = k * dt
    sample = read_encoders(t, q, dq)
    if sample is None:
        tau = ctrl.missed(t)
    else:
        if ctrl.mode == "brake":
            print(f"t = {t:.3f} s: sensor back after {ctrl.fault}, resume")
            ctrl.resume()
        tau = ctrl.step(t, q=sample[0], dq=sample[1])
    log["t"].append(t)
    log["tau"].append(tau.copy())
    log["mode"].append(ctrl.mode)
    log["q"].append(q.copy())
    log["q_d"].append(ctrl.reference(t).q_d)
    q, dq = arm.step(t, q, dq, tau)[:2]  # one control period of the arm

t = np.array(log["t"])
modes = np.array(log["mode"])
for mode in ("normal", "hold", "brake"):
    print(f"{mode:6s}: {np.sum(modes == mode) * dt * 1e3:6.0f} ms")

# %%
# ## What the arm received
#
# The shaded spans are the hold (the last torque) and the brake (τ = G(q) − D q̇).

tau, q_log, q_d = np.array(log["tau"]), np.array(log["q"]), np.array(log["q_d"])
fig, (ax_t, ax_q) = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
for ax in (ax_t, ax_q):
    for mode, colour in (("hold", "#ffbb78"), ("brake", "#ff9896")):
        inside = modes == mode
        if inside.any():
            ax.axvspan(t[inside][0], t[inside][-1] + dt, color=colour, alpha=0.6, lw=0,
                       label=mode)
for j in range(n):
    ax_t.plot(t, tau[:, j], lw=1, label=f"τ (q{j + 1})")
    ax_q.plot(t, q_log[:, j], lw=1.2, label=f"q{j + 1}")
    ax_q.plot(t, q_d[:, j], "k--", lw=0.8)
ax_t.set(ylabel="torque sent [N·m]", title="the torque through a 150 ms sensor dropout")
ax_q.set(xlabel="t [s]", ylabel="joint angle [rad]", title="the arm (dashed: desired)")
ax_t.legend(fontsize=8, ncols=4)
ax_q.legend(fontsize=8, ncols=4)
fig.tight_layout()
plt.show()
