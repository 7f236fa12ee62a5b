"""The picture of the README and the site's start page, from two runs of the reference case.

    python docs/assets/hero.py          # writes docs/assets/hero.png (about 3 s)

The paper's exoskeleton, the ``default`` preset of ``configs/exo2dof.yaml`` (``elregion
simulate``), once with AFRBC and once with the damped least-squares baseline (``--controller
dls``): the elbow angle q2 against its external singular region |q2| < b, and the tool's error.
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import elregion  # noqa: E402

OUT = Path(__file__).with_name("hero.png")


def run(controller: str) -> elregion.SimulationResult:
    """The reference case with ``controller``."""
    scenario, preset = elregion.load_scenario("exo2dof", "default")
    scenario = elregion.apply_overrides(scenario, {"controller": controller})
    return elregion.simulate(elregion.build(scenario, preset))


def main() -> None:
    """Run both and draw the picture."""
    afrbc, dls = run("afrbc"), run("dls")
    b = float(afrbc.region_radii[0])  # the external region of q2 = 0 [rad]
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.4), dpi=110)
    t = afrbc.t
    left.axhspan(-b, b, color="#d62728", alpha=0.15, lw=0,
                 label=f"singular region |q2| < {b:.2f} rad")
    left.plot(t, afrbc.q_d[:, 1], "k--", lw=1.2, label="desired q2")
    left.plot(dls.t, dls.q[:, 1], color="#ff7f0e", lw=1.3, label="dls: the elbow flips")
    left.plot(t, afrbc.q[:, 1], color="#7b3fb5", lw=1.6, label="afrbc")
    left.set(xlabel="t [s]", ylabel="elbow q2 [rad]", xlim=(0, t[-1]),
             title="the desired path runs into the stretched-arm singularity q2 = 0")
    left.legend(fontsize=7.5, loc="upper right", ncols=2)
    for r, colour, name in ((dls, "#ff7f0e", "dls"), (afrbc, "#7b3fb5", "afrbc")):
        err = np.linalg.norm(r.x - r.x_d, axis=1) * 1e3
        rmse = r.metrics()["task_rmse_m"] * 1e3
        right.plot(r.t, err, color=colour, lw=1.2, label=f"{name}: RMSE after 5 s {rmse:.2f} mm")
    right.set(xlabel="t [s]", ylabel="tool position error [mm]", xlim=(0, t[-1]), ylim=(0, 30),
              title="AFRBC holds the arm just outside the region and keeps tracking")
    right.legend(fontsize=7.5, loc="upper right")
    for ax in (left, right):
        ax.title.set_fontsize(9)
        ax.grid(alpha=0.3)
    fig.suptitle("The paper's 2-DoF exoskeleton, 20 s, model 20 % heavy, friction and sensor "
                 "noise (elregion simulate)", fontsize=10)
    fig.tight_layout()
    fig.savefig(os.environ.get("HERO_OUT", OUT))


if __name__ == "__main__":
    main()
