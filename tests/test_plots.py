"""The run figures of elregion.viz.plots (paper Figs. 7–16) drawn from short simulations."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")
from PIL import Image  # noqa: E402  (matplotlib depends on Pillow)

from elregion.exceptions import InvalidOutputPath  # noqa: E402
from elregion.sim import SimulationResult, simulate  # noqa: E402
from elregion.viz import plots  # noqa: E402
from elregion.viz.plots import FIGURES, plot_run  # noqa: E402
from elregion.viz.plots import view as view_module  # noqa: E402
from tests.conftest import scenario  # noqa: E402

EXPECTED = [
    "joint_tracking.png", "joint_errors.png", "torques.png", "coefficients.png",
    "approximator.png", "channels.png", "task_path.png", "singularity.png", "task_error.png",
]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def afrbc_run(build) -> SimulationResult:
    return simulate(build(scenario(duration=1.0), "default"))


@pytest.fixture(scope="module")
def dls_run(build) -> SimulationResult:
    return simulate(build(scenario(duration=0.5, controller="dls"), "default"))


def _check_pngs(paths: list[Path], out: Path) -> None:
    assert [p.name for p in paths] == EXPECTED
    assert all(p.parent == out for p in paths)
    for p in paths:
        assert p.is_file(), p
        assert p.read_bytes()[:8] == PNG_SIGNATURE, p
        assert 10_000 < p.stat().st_size < 2_000_000, (p, p.stat().st_size)
        with Image.open(p) as img:
            img.verify()
        with Image.open(p) as img:
            w, h = img.size
        assert w >= 600 and h >= 300, (p, img.size)
    # Atomic writes leave no temporary files behind.
    assert sorted(f.name for f in out.iterdir()) == sorted(EXPECTED)


def test_registry_lists_the_expected_files():
    assert list(FIGURES) == EXPECTED


@pytest.mark.slow
def test_plot_run_writes_every_figure(afrbc_run, tmp_path):
    out = tmp_path / "plots"  # created: its parent exists
    paths = plot_run(afrbc_run, out)
    _check_pngs(paths, out)


@pytest.mark.slow
def test_a_controller_without_coefficients_still_gets_every_figure(dls_run, tmp_path):
    assert not {"coefficients", "k_p", "theta_norm"} & set(dls_run.channels)
    assert {"sigma_min", "damping"} <= set(dls_run.channels)  # drawn in channels.png
    paths = plot_run(dls_run, tmp_path / "dls")
    _check_pngs(paths, tmp_path / "dls")


def test_plots_read_regions_and_channels_from_the_run_not_from_constants(afrbc_run):
    # A planar run carries its regions' bands: the task-path figure draws them whatever the
    # robot is called; a run without bands draws none.
    view = plots.View(afrbc_run)
    assert view.bands is not None
    np.testing.assert_allclose([r["r_out"] for r in view.bands["regions"]],
                               afrbc_run.region_bands[:, 1])
    renamed = plots.View(dataclasses.replace(afrbc_run, robot="my_arm")).bands
    assert renamed is not None and renamed["regions"] == view.bands["regions"]
    unbanded = dataclasses.replace(afrbc_run, region_bands=np.full((2, 2), np.nan))
    assert plots.View(unbanded).bands is None
    assert plots._other_channels(afrbc_run) == ["push_norm", "potential", "z2", "A1", "alpha1",
                                                "s", "budget_scale", "torque_guard"]


@pytest.mark.slow
def test_huge_and_non_finite_values_are_drawn(afrbc_run, tmp_path):
    # What the paper preset does (1e7 N·m commands) and a run cut by a divergence (NaN tail).
    k = len(afrbc_run.t)
    tau_cmd = afrbc_run.tau_cmd.copy()
    tau_cmd[5:20, 1] = 3e7
    tau_cmd[30, 0] = np.inf
    q = afrbc_run.q.copy()
    q[k - 50:] = np.nan
    theta = afrbc_run.channels["theta_norm"].copy()
    theta[10:] = 1.8e3
    channels = {**afrbc_run.channels, "theta_norm": theta}
    broken = dataclasses.replace(afrbc_run, tau_cmd=tau_cmd, q=q, channels=channels,
                                 diverged=True, diverged_at=float(afrbc_run.t[k - 50]))
    paths = plot_run(broken, tmp_path / "broken")
    _check_pngs(paths, tmp_path / "broken")


def test_missing_parent_raises_and_writes_nothing(afrbc_run, tmp_path):
    out = tmp_path / "missing" / "plots"
    with pytest.raises(InvalidOutputPath, match="does not exist"):
        plot_run(afrbc_run, out)
    assert list(tmp_path.iterdir()) == []


def test_a_file_in_the_way_raises(afrbc_run, tmp_path):
    target = tmp_path / "plots"
    target.write_text("not a folder")
    with pytest.raises(InvalidOutputPath, match="not a folder"):
        plot_run(afrbc_run, target)
    assert target.read_text() == "not a folder"


def test_a_failing_figure_leaves_no_partial_file(afrbc_run, tmp_path, monkeypatch):
    def good(fig, view):
        fig.add_subplot().plot([0.0, 1.0])

    def bad(fig, view):  # fails while rendering, i.e. inside the atomic write
        fig.add_subplot().set_title(r"$\frac{$")

    size = (3.0, 2.0)
    monkeypatch.setattr(plots, "FIGURES", {"good.png": (good, lambda v: size),
                                           "bad.png": (bad, lambda v: size)})
    with pytest.raises(ValueError):
        plot_run(afrbc_run, tmp_path)
    assert sorted(f.name for f in tmp_path.iterdir()) == ["good.png"]


def test_envelope_keeps_a_one_sample_spike_and_gaps():
    y = np.zeros(20_001)
    y[12_345] = 1e7
    y[500:520] = np.nan
    idx = view_module._envelope(y, max_points=1000)
    assert len(idx) <= 1010
    assert 12_345 in idx
    assert np.all(np.diff(idx) > 0) and idx[0] == 0 and idx[-1] == len(y) - 1
    assert np.any(np.isnan(y[idx]))  # the NaN gap is kept as a gap
