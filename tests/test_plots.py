"""The run figures of elregion.viz.plots (paper Figs. 7–16) drawn from short simulations."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")
from PIL import Image  # noqa: E402  (matplotlib depends on Pillow)

from elregion.exceptions import InvalidOutputPath  # noqa: E402
from elregion.simulation.loop import SimulationResult, simulate  # noqa: E402
from elregion.viz import plots  # noqa: E402
from elregion.viz.plots import FIGURES, names, plot_run, ticks  # noqa: E402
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
                                                "s", "budget_scale", "torque_guard",
                                                "boundary_layer", "pull_stiffness_scale"]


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


# ----------------------------------------------------------------------------- readable axes
def _drawn(draw, view, size=(9.0, 12.0)):
    """A figure drawn by ``draw`` (not saved), its text laid out."""
    fig = plots._matplotlib()(figsize=size)
    draw(fig, view)
    fig.canvas.draw()
    return fig


def test_channel_panels_are_named_in_words_with_the_symbol_and_unit(afrbc_run):
    fig = _drawn(plots.timeseries._channels, plots.View(afrbc_run))
    panels = {ax.get_title(loc="left"): ax for ax in fig.axes}
    z2 = panels["velocity error z₂ = q̇ − α₁ [rad/s]"]
    assert z2.get_ylabel() == "z₂ [rad/s]"
    assert [t.get_text() for t in z2.get_legend().get_texts()][:2] == ["z₂ (q1)", "z₂ (q2)"]
    assert panels["size of the region push ‖Δε_q‖ [rad/s]"].get_ylabel() == "‖Δε_q‖ [rad/s]"
    assert len(panels) == len(plots._other_channels(afrbc_run))
    for title, ax in panels.items():
        # Words first, a unit on the axis, no bare equation number.
        assert re.match(r"[a-z][a-z-]{2,} ", title), title
        assert re.search(r"\[[^\]]+\]$", ax.get_ylabel()), ax.get_ylabel()
        assert not re.search(r"\(\d+\)|eq\.", title + ax.get_ylabel()), title


def test_every_channel_of_the_built_in_laws_has_a_name_in_words(afrbc_run):
    for name in plots._other_channels(afrbc_run):
        assert name in names.CHANNEL_NAMES, name


def test_a_signal_constant_to_rounding_is_drawn_around_its_value_without_an_offset(afrbc_run):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    values = 1.0 + np.array([0.0, 6e-16, -6e-16, 1.3e-15])
    ax.plot(np.arange(4), values)
    assert view_module._fit_scale(ax, values, 1.0, "scale", "-") == []
    fig.canvas.draw()
    assert ax.get_ylim() == pytest.approx((0.95, 1.05))
    assert ax.yaxis.get_major_formatter().get_offset() == ""
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert "1.00" in labels or "1.0" in labels, labels
    plt.close(fig)


def test_a_channel_no_table_knows_is_named_by_its_declaration():
    from elregion.controllers.base import Channel

    named = names.channel_name("grip_force", Channel((), "N", "force of the gripper"))
    assert named.title == "force of the gripper [N]"
    assert named.axis_label == "grip_force [N]"
    dimensionless = names.channel_name("ratio", Channel((), "-", "a ratio"))
    assert dimensionless.axis_label == "ratio [–]"
    assert names.channel_name("mystery", None).axis_label == "mystery [?]"
    assert names.channel_name("budget_scale", Channel((), "-", "…")).title.endswith(
        "(1: all) [–]")


def test_every_labelled_axis_of_every_figure_has_a_unit(afrbc_run):
    view = plots.View(afrbc_run)
    for name, (draw, size) in FIGURES.items():
        fig = _drawn(draw, view, size(view))
        for ax in fig.axes:
            for label in (ax.get_xlabel(), ax.get_ylabel()):
                if label:
                    assert re.search(r"\[[^\]]+\]", label), (name, label)
            if ax.axison and ax.lines:  # a panel that draws something names its y axis
                assert ax.get_ylabel(), name


@pytest.mark.parametrize(
    ("vmin", "vmax", "linthresh", "room"),
    [(-3.6, 11.0, 0.00309, 5), (-1.2e7, 12.0, 1.83, 6), (0.0, 6e3, 1.2e-6, 5),
     (1.5, 1.3e5, 23.8, 5), (-5.0, 0.008, 0.003, 4), (-4.0, 4.0, 1e-9, 7)],
)
def test_symlog_ticks_fit_the_room_and_label_the_same_decades_on_both_sides(
        vmin, vmax, linthresh, room):
    majors, minors = ticks.symlog_ticks(vmin, vmax, linthresh, room)
    assert 2 <= len(majors) <= room
    assert all(vmin <= v <= vmax for v in majors + minors)
    assert not set(majors) & set(minors)
    assert (0.0 in majors) == (vmin <= 0.0 <= vmax)
    # Outside 0, labels are decades beyond the linear part, or one 1-2-5 value on a side that
    # has no such decade (or, on an axis of one sign, within the linear part).
    def decade(v: float) -> bool:
        return math.isclose(math.log10(abs(v)), round(math.log10(abs(v))))

    decades = [v for v in majors if v and abs(v) >= linthresh and decade(v)]
    for sign in (1, -1):
        others = [v for v in majors if v * sign > 0 and v not in decades]
        assert len(others) <= 1
        assert not others or not [v for v in decades if v * sign > 0] or (
            abs(others[0]) < linthresh and not vmin <= 0 <= vmax)
    pos = {round(math.log10(v)) for v in decades if v > 0}
    neg = {round(math.log10(-v)) for v in decades if v < 0}
    if pos and neg:  # the decades both sides reach are labelled alike
        both = range(max(min(pos), min(neg)), min(max(pos), max(neg)) + 1)
        assert {e for e in pos if e in both} == {e for e in neg if e in both}
    # Every decade beyond the linear part is a tick, labelled or not.
    first = math.ceil(math.log10(linthresh) - 1e-9)
    for sign, extent in ((1, vmax), (-1, -vmin)):
        expected = {sign * 10.0 ** e for e in range(first, 30) if 10.0 ** e <= extent}
        assert {v for v in majors + minors if sign * v >= 10.0 ** first} == expected


def test_symlog_axis_labels_are_spaced_not_crowded():
    # z2 of the default exoskeleton run: 3e-3 rad/s typical, 3.5 rad/s at the start.
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 20.0, 4000)
    z2 = 3e-3 * rng.standard_normal(4000)
    z2[:40] = np.linspace(3.5, -1.2, 40)
    fig = plots._matplotlib()(figsize=(9.0, 2.0))
    ax = fig.add_subplot()
    ax.plot(t, z2)
    notes = view_module._fit_scale(ax, z2, view_module.typical_size(z2), "z₂", "rad/s")
    assert ax.get_yscale() == "symlog" and "linear within ±" in notes[0]
    fig.canvas.draw()
    lo, hi = ax.get_ylim()
    labelled = [(tick.get_loc(), tick.label1.get_window_extent())
                for tick in ax.yaxis.get_major_ticks()
                if tick.label1.get_text() and lo <= tick.get_loc() <= hi]
    assert 3 <= len(labelled) <= ax.get_window_extent().height // ticks.TICK_SPACING_PX
    y = sorted(box.y0 for _, box in labelled)
    heights = [box.height for _, box in labelled]
    assert min(np.diff(y)) > 1.3 * max(heights)  # a label's height of space between labels
    # matplotlib's own locator labels every decade here: 8 labels in this panel.
    from matplotlib.ticker import SymmetricalLogLocator

    default = SymmetricalLogLocator(linthresh=view_module.typical_size(z2), base=10)
    assert len([v for v in default.tick_values(lo, hi) if lo <= v <= hi]) > len(labelled) + 2
