"""
# A sweep on Dask

`elregion sweep` from Python: a grid of scenario keys times seeded samples, one Dask task per
run on a local cluster of two worker processes (bound to 127.0.0.1), the rows in a plain CSV
with its JSON sidecar, and the error–effort trade-off of every setting. Here the radius of the
exoskeleton's external region against the controller's mass error, two samples each (their
noise seeds and starts near q0 drawn from the sweep's seed), 4 s runs.

The same from the command line:

    elregion sweep --config exo2dof --param b_E=0.2,0.3 --param mass_error=0,0.2
                   --param duration=4 --samples 2 --workers 2 --out sweep.csv --plot tradeoff.png

(one line).
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

import elregion
from elregion.sweep.definition import SweepDefinition
from elregion.sweep.engine import run_sweep
from elregion.sweep.grid import parse_grid
from elregion.sweep.summary import plot_tradeoff, summarise

scenario, preset = elregion.load_scenario("exo2dof", "default")
scenario = elregion.apply_overrides(scenario, {"duration": 4.0})
definition = SweepDefinition(scenario, preset,
                             grid=parse_grid(["b_E=0.2,0.3", "mass_error=0,0.2"]),
                             samples=2, seed=0)
if __name__ == "__main__":  # Dask's worker processes import this file again: run it once
    print(f"{definition.n_settings} settings x {definition.samples} samples = "
          f"{definition.n_runs} runs")
    out = Path(tempfile.mkdtemp()) / "sweep.csv"
    outcome = run_sweep(definition, out, workers=2)
    print(f"{len(outcome.ran)} runs in {outcome.elapsed_s:.1f} s; {out.name} and "
          f"{out.name}.json written")
    summary = summarise(outcome.rows, definition)
    print(summary.text())

# %%
# ## The trade-off
#
# Task RMSE against the effort beyond gravity over the metrics' window, one marker per setting
# with the spread of its samples; the best by each is ringed.

if __name__ == "__main__":
    png = plot_tradeoff(summary, out.with_suffix(".png"))  # what `--plot tradeoff.png` writes
    fig, ax = plt.subplots(figsize=(9, 6))
    ax.imshow(plt.imread(png))
    ax.set_axis_off()
    fig.tight_layout(pad=0)
    plt.show()
