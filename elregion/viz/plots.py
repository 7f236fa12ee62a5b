"""The paper's result figures (Sec. V, Figs. 7–16) drawn from one :class:`SimulationResult`.

:func:`plot_run` only reads the result: every number drawn is a logged array or is computed by
:mod:`elregion.metrics`. One PNG per concept:

================================  ========================================================
``joint_tracking.png``            q and q_d per joint (Figs. 7–8), time inside a region shaded
``joint_errors.png``              q − q_d per joint (Fig. 11)
``torques.png``                   applied τ, commanded τ_cmd where it differs, ±limit (Fig. 12)
``coefficients.png``              tuned β, η, k_p, k_x (Figs. 13–14)
``approximator.png``              ‖Θ̂‖ of the fuzzy approximator (Fig. 15)
``channels.png``                  every other signal the controller logged, one panel each
``task_path.png``                 desired and actual tool path with the singular regions (Fig. 16)
``singularity.png``               s(q) on a log scale and ρ of every region
``task_error.png``                ‖p − p_d‖ with the RMSE window of :mod:`elregion.metrics`
================================  ========================================================

Runs that blow up (the ``paper`` preset commands ~10⁷ N·m) stay readable: an axis whose data
exceed their typical size by more than :data:`SYMLOG_FACTOR` switches to a symmetric-log scale
and says so in a note; non-finite samples are left out, with a note. Time plots shade the
time inside a singular region (ρ < 1) and, for region controllers, the band
1 ≤ ρ < 1 + ``push_margin`` where the controller already pushes. Long series are reduced
to about :data:`MAX_POINTS` points per line by keeping each bucket's minimum and maximum (and
its first non-finite sample), so spikes and gaps survive the reduction.

The controller's signals are read by channel name (``coefficients``, ``k_p``, ``k_x``,
``theta_norm``; :attr:`SimulationResult.channels`): a figure whose channels a run lacks says so,
and ``channels.png`` draws whatever else a controller logs, with the units it declared. The
singular regions of a planar task are drawn as the bands of tool distance the run saved
(``region_bands``, ``push_bands``), not from any robot's constants.

matplotlib is imported only when :func:`plot_run` runs, and the figures are drawn with the
object API on an Agg canvas (no pyplot, no global backend state).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from elregion.exceptions import InvalidOutputPath
from elregion.io import atomic_path, check_output_path
from elregion.metrics import RMSE_WINDOW_START_S, metrics_from_arrays

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from elregion.sim import SimulationResult

__all__ = ["FIGURES", "MAX_POINTS", "SYMLOG_FACTOR", "plot_run"]

MAX_POINTS = 3000
"""Most points drawn per line (bucketed min/max of the samples)."""

SYMLOG_FACTOR = 50.0
"""An axis turns symmetric-log when its data exceed this many times their typical size."""

DPI = 110

# Channels that have a figure of their own (the rest go to channels.png).
_DRAWN_CHANNELS = ("coefficients", "k_p", "k_x", "theta_norm")

_KIND_COLOR = {"external": "tab:red", "internal": "tab:orange"}
_REGION_SHADE = dict(color="tab:red", alpha=0.22, lw=0)
_PUSH_SHADE = dict(color="tab:purple", alpha=0.07, lw=0)


# ----------------------------------------------------------------------------- public entry
def plot_run(result: SimulationResult, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write the paper's result figures of one run as PNGs in ``out_dir``.

    The folder is created if its parent exists; each file is written atomically (a failed plot
    leaves no partial PNG behind). See the module docstring for the files.

    Args:
        result: The run, from :func:`elregion.sim.simulate` or :func:`elregion.sim.load_result`.
        out_dir: Destination folder.

    Returns:
        The written PNG paths, in the order of :data:`FIGURES`.

    Raises:
        InvalidOutputPath: ``out_dir`` is not a folder, or its parent is missing or unwritable
            (checked before anything is drawn or written).
        ImportError: matplotlib is not installed.
    """
    out = check_output_path(out_dir, what="--plots", directory=True)
    if out is None:
        raise InvalidOutputPath(f"--plots {out_dir}: give a folder for the PNGs")
    figure_cls = _matplotlib()
    out.mkdir(exist_ok=True)
    view = _View(result)
    written = []
    for name, (draw, size) in FIGURES.items():
        # Fixed margins in inches (_arrange): the constrained layout engine makes a full set
        # of plots about 1.5 times slower.
        fig = figure_cls(figsize=size(view))
        draw(fig, view)
        path = out / name
        with atomic_path(path) as tmp:
            # Light zlib compression: encoding is a large share of the time, files stay small.
            fig.savefig(tmp, dpi=DPI, format="png", pil_kwargs={"compress_level": 2})
        written.append(path)
    return written


def _matplotlib() -> Callable[..., Figure]:
    """A Figure factory on the Agg canvas (matplotlib imported here, lazily)."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("elregion plots need matplotlib: pip install 'matplotlib>=3.7'") from e

    def make(**kwargs: Any) -> Figure:
        fig = Figure(**kwargs)
        FigureCanvasAgg(fig)
        return fig

    return make


# ----------------------------------------------------------------------------- shared view
class _View:
    """What every figure reads from the result: names, flags, title (no new physics)."""

    def __init__(self, r: SimulationResult) -> None:
        self.r = r
        self.t = np.asarray(r.t, dtype=float)
        self.n = r.q.shape[1]
        self.inside = np.asarray(r.in_region)
        regions = r.scenario.get("regions") or {}
        margin = float(regions.get("push_margin", 0.0) or 0.0)
        # A region controller (it logs its push) pushes from (1 + push_margin)·b, i.e. where
        # ρ < 1 + push_margin; other controllers have no push band.
        if "push_norm" not in r.channels:
            margin = 0.0
        self.push_margin = margin
        self.in_push = (np.any(r.rho < 1.0 + margin, axis=1) & ~self.inside
                        if margin > 0 and r.rho.shape[1] else np.zeros(len(self.t), dtype=bool))
        self.dt = r.dt if r.dt > 0 else 1.0
        head = f"{r.robot} · {r.controller} · preset {r.preset!r}"
        if r.diverged:
            at = "?" if r.diverged_at is None else f"{r.diverged_at:.4g}"
            head += f" · DIVERGED at t = {at} s"
        self.head = head
        self.axis_names = _position_axis_names(r.position_axes, r.task_axes)
        axes_rows = np.asarray(r.position_axes, dtype=float).reshape(-1, 3)
        self.coords = _finite(r.p @ axes_rows.T)
        self.coords_d = _finite(r.p_d @ axes_rows.T)
        self.bands = _planar_bands(r, axes_rows, margin) if axes_rows.shape[0] == 2 else None

    def title(self, fig: Figure, what: str) -> None:
        fig.suptitle(f"{what}\n{self.head}", fontsize=10)

    def time_axes(self, ax: Axes, *, last: bool, shade: bool = True,
                  shade_label: bool = True) -> None:
        """Shade the time inside a singular region, mark a divergence, label t on the last.

        Args:
            ax: A time-series panel.
            last: It is the bottom panel (gets the t label).
            shade: Shade the time inside a region and inside the controller's push band.
            shade_label: Give the shading legend entries.
        """
        if shade:
            _shade(ax, self.t, self.inside, self.dt, "inside a singular region (ρ < 1)",
                   _REGION_SHADE, shade_label)
            _shade(ax, self.t, self.in_push, self.dt,
                   f"in the push band only (1 ≤ ρ < {1 + self.push_margin:g})", _PUSH_SHADE,
                   shade_label)
        if self.r.diverged and self.r.diverged_at is not None:
            ax.axvline(self.r.diverged_at, color="k", ls="-.", lw=1, label="diverged")
        if len(self.t) > 1:
            ax.set_xlim(self.t[0], self.t[-1])
        ax.grid(True, lw=0.3, alpha=0.6)
        if last:
            ax.set_xlabel("t [s]")


def _position_axis_names(axes: np.ndarray, task_axes: tuple[str, ...]) -> list[str]:
    """Names of the task's translation axes: the world axis a unit row picks, else the task's."""
    names = []
    for i, row in enumerate(np.asarray(axes, dtype=float)):
        k = int(np.argmax(np.abs(row)))
        if np.isclose(abs(row[k]), 1.0, atol=1e-8):
            names.append(("-" if row[k] < 0 else "") + "xyz"[k])
        else:
            names.append(task_axes[i] if i < len(task_axes) else f"u{i + 1}")
    return names


def _rows(view: _View, per_row: float = 1.7) -> tuple[float, float]:
    return 9.0, 1.2 + per_row * view.n


# ----------------------------------------------------------------------------- helpers
def _envelope(y: np.ndarray, max_points: int = MAX_POINTS) -> np.ndarray:
    """Indices of ``y`` keeping each bucket's minimum and maximum (time order).

    A bucket with a non-finite sample also keeps the first of them, so gaps stay gaps.
    """
    k = len(y)
    if k <= max_points:
        return np.arange(k)
    per = math.ceil(k / (max_points // 2))
    nb = math.ceil(k / per)
    pad = np.full(nb * per - k, np.nan)
    yy = np.concatenate([np.asarray(y, dtype=float), pad]).reshape(nb, per)
    finite = np.isfinite(yy)
    lo = np.where(finite, yy, np.inf).argmin(axis=1)
    hi = np.where(finite, yy, -np.inf).argmax(axis=1)
    base = np.arange(nb) * per
    has_gap = (~finite).any(axis=1)
    gaps = (base + (~finite).argmax(axis=1))[has_gap]  # first non-finite sample of a bucket
    idx = np.unique(np.concatenate([base + lo, base + hi, gaps, [0, k - 1]]))
    return idx[idx < k]


def _finite(y: np.ndarray) -> np.ndarray:
    y = np.asarray(y, dtype=float)
    return np.where(np.isfinite(y), y, np.nan)


def _line(ax: Axes, t: np.ndarray, y: np.ndarray, **kwargs: Any) -> None:
    idx = _envelope(y)
    ax.plot(t[idx], _finite(y[idx]), **kwargs)


def _note(ax: Axes, lines: list[str]) -> None:
    lines = [s for s in lines if s]
    if lines:
        ax.text(0.005, 0.02, "\n".join(lines), transform=ax.transAxes, fontsize=7,
                va="bottom", ha="left", color="0.2",
                bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.7", alpha=0.85))


def _fit_scale(ax: Axes, values: np.ndarray, typical: float, what: str, unit: str) -> list[str]:
    """Switch to symlog when ``values`` exceed ``typical`` a lot; notes on what was done."""
    v = np.asarray(values, dtype=float)
    notes = []
    bad = int(np.sum(~np.isfinite(v)))
    if bad:
        notes.append(f"{bad} non-finite sample(s) of {what} not drawn")
    fin = np.abs(v[np.isfinite(v)])
    if fin.size and typical > 0 and fin.max() > SYMLOG_FACTOR * typical:
        ax.set_yscale("symlog", linthresh=typical, linscale=2.5)  # room for the linear part
        notes.append(f"symlog axis (linear within ±{typical:.3g} {unit}): {what} reaches "
                     f"{fin.max():.3g} {unit}")
    return notes


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (exclusive) indices of the runs of True in ``mask``."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    d = np.diff(m.astype(np.int8))
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1)


def _shade(ax: Axes, t: np.ndarray, mask: np.ndarray, dt: float, label: str,
           style: dict[str, Any], with_label: bool = True) -> None:
    """Shade the time where ``mask`` holds (one collection however many runs).

    For display only, runs closer than 0.5 % of the plotted span are merged and shorter runs
    widened to that, so a stay of a few samples stays visible and chatter at a boundary does
    not draw hundreds of slivers; the label gives the true total time.
    """
    start, end = _runs(mask)
    if not len(start) or not len(t):
        return
    t0 = t[start]
    t1 = np.where(end < len(t), t[np.minimum(end, len(t) - 1)], t[-1] + dt)
    # As metrics_from_arrays counts it: each held sample (all but the last) lasts dt.
    total = float(np.sum(np.asarray(mask, dtype=bool)[: max(len(t) - 1, 1)]) * dt)
    min_width = 0.005 * max(float(t[-1] - t[0]), dt)
    first = np.r_[True, t0[1:] - t1[:-1] >= min_width]  # runs that open a merged span
    s0 = t0[first]
    s1 = np.maximum.reduceat(t1, np.flatnonzero(first))
    width = np.maximum(s1 - s0, min_width)
    ax.broken_barh(list(zip(s0, width)), (0, 1), transform=ax.get_xaxis_transform(),
                   label=f"{label}: {total:.3g} s" if with_label else None, **style)


def _figure_legend(fig: Figure, handles: list[Any], labels: list[str], ncols: int = 4) -> int:
    """One legend for a stack of panels, under the time axis; returns its number of rows."""
    if not handles:
        return 0
    ncols = min(len(handles), ncols)
    fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.005), ncols=ncols,
               fontsize=7, framealpha=0.85)
    return math.ceil(len(handles) / ncols)


def _arrange(fig: Figure, *, legend_rows: int = 0, titled: bool = False, left: float = 0.95,
             hspace: float = 0.15, wspace: float = 0.3) -> None:
    """Place the panels with fixed margins [in]: title on top, t label and legend below."""
    w, h = fig.get_size_inches()
    top = 0.75 + (0.25 if titled else 0.0)
    bottom = 0.5 + (0.2 * legend_rows + 0.12 if legend_rows else 0.0)
    fig.subplots_adjust(left=left / w, right=1 - 0.25 / w, top=1 - top / h, bottom=bottom / h,
                        hspace=hspace, wspace=wspace)


def _legend(ax: Axes, **kwargs: Any) -> None:
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        # A fixed place: loc="best" would scan every drawn point.
        ax.legend(loc=kwargs.pop("loc", "upper right"), fontsize=7, framealpha=0.85, **kwargs)


def _note_figure(fig: Figure, view: _View, what: str, message: str) -> None:
    view.title(fig, what)
    ax = fig.add_subplot()
    ax.set_axis_off()
    ax.text(0.5, 0.5, message, ha="center", va="center", fontsize=11, wrap=True,
            transform=ax.transAxes)


# ----------------------------------------------------------------------------- figures
def _joint_tracking(fig: Figure, view: _View) -> None:
    """Figs. 7–8: q and q_d of every joint."""
    r = view.r
    view.title(fig, "Joint tracking: actual q and desired q_d (paper Figs. 7–8)")
    axes = fig.subplots(view.n, 1, sharex=True, squeeze=False)[:, 0]
    for j, ax in enumerate(axes):
        _line(ax, view.t, r.q_d[:, j], color="k", ls="--", lw=1.0, label="desired $q_d$")
        _line(ax, view.t, r.q[:, j], color="C0", lw=1.2, label="actual $q$")
        ax.set_ylabel(f"{r.joint_names[j]} [rad]")
        notes = _fit_scale(ax, r.q[:, j], math.pi, "q", "rad")
        view.time_axes(ax, last=j == view.n - 1)
        _note(ax, notes)
    _arrange(fig, legend_rows=_figure_legend(fig, *axes[0].get_legend_handles_labels()))


def _joint_errors(fig: Figure, view: _View) -> None:
    """Fig. 11: q − q_d of every joint."""
    r = view.r
    view.title(fig, "Joint tracking error q − q_d (paper Fig. 11)")
    axes = fig.subplots(view.n, 1, sharex=True, squeeze=False)[:, 0]
    err = r.q - r.q_d
    for j, ax in enumerate(axes):
        ax.axhline(0.0, color="0.5", lw=0.6)
        _line(ax, view.t, err[:, j], color="C0", lw=1.0, label="$q - q_d$")
        ax.set_ylabel(f"{r.joint_names[j]} error [rad]")
        notes = _fit_scale(ax, err[:, j], math.pi, "q − q_d", "rad")
        fin = np.abs(err[:, j][np.isfinite(err[:, j])])
        if fin.size:
            notes.insert(0, f"max |q − q_d| = {fin.max():.3g} rad")
        view.time_axes(ax, last=j == view.n - 1)
        _note(ax, notes)
    _arrange(fig, legend_rows=_figure_legend(fig, *axes[0].get_legend_handles_labels()))


def _torques(fig: Figure, view: _View) -> None:
    """Fig. 12: applied torque, the command where saturation changed it, the limits."""
    r = view.r
    view.title(fig, "Joint torques: applied τ, commanded τ_cmd where it differs (paper Fig. 12)")
    axes = fig.subplots(view.n, 1, sharex=True, squeeze=False)[:, 0]
    labelled = False
    for j, ax in enumerate(axes):
        lim = float(r.torque_limit[j])
        tau, cmd = r.tau[:, j], r.tau_cmd[:, j]
        differs = ~np.isclose(cmd, tau, rtol=1e-9, atol=1e-9) & np.isfinite(cmd)
        _line(ax, view.t, tau, color="C0", lw=1.0, label="applied τ")
        notes = [f"limit ±{lim:.3g} N·m"]
        if np.any(differs):
            shown = np.where(differs, cmd, np.nan)
            _line(ax, view.t, shown, color="k", ls="--", lw=0.8, marker=".", ms=2,
                  label=None if labelled else "commanded τ_cmd (where saturation changed it)")
            labelled = True
            notes[0] += (f"; τ_cmd differs at {int(differs.sum())} samples, peak "
                         f"|τ_cmd| = {np.max(np.abs(cmd[differs])):.3g} N·m")
        if math.isfinite(lim):
            ax.axhline(lim, color="0.4", ls=":", lw=1, label="±torque limit")
            ax.axhline(-lim, color="0.4", ls=":", lw=1)
        ax.set_ylabel(f"{r.joint_names[j]} [N·m]")
        typical = lim if math.isfinite(lim) and lim > 0 else 1.0
        notes += _fit_scale(ax, np.concatenate([tau, cmd]), typical, "|τ_cmd|", "N·m")
        view.time_axes(ax, last=j == view.n - 1)
        _note(ax, notes)
    handles: list[Any] = []
    names: list[str] = []
    for ax in axes:  # the command's entry may come from any joint
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in names:
                handles.append(h)
                names.append(lab)
    _arrange(fig, legend_rows=_figure_legend(fig, handles, names, ncols=3))


def _coefficients(fig: Figure, view: _View) -> None:
    """Figs. 13–14: β (external regions), η (internal), k_p and k_x over time."""
    r = view.r
    what = "Tuned coefficients β, η, k_p, k_x (paper Figs. 13–14)"
    panels: list[tuple[str, list[tuple[np.ndarray, str, str]]]] = []
    coefficients, k_p, k_x = (r.channels.get(c) for c in ("coefficients", "k_p", "k_x"))
    if coefficients is not None:
        for kind, symbol in (("external", "β"), ("internal", "η")):
            series = [(coefficients[:, i], f"{symbol} of region {r.region_names[i]}", f"C{i}")
                      for i, k in enumerate(r.region_kinds)
                      if k == kind and i < coefficients.shape[1]
                      and np.any(np.isfinite(coefficients[:, i]))]
            if series:
                panels.append((f"{symbol} ({kind}) [–]", series))
    if k_p is not None and np.any(np.isfinite(k_p)):
        panels.append(("$k_p$ [–]", [(k_p, "$k_p$ (task-prioritised region)", "C2")]))
    kx = [] if k_x is None else [
        (k_x[:, i], f"$k_x$ of internal task region {i + 1}", f"C{4 + i}")
        for i in range(k_x.shape[1]) if np.any(np.isfinite(k_x[:, i]))]
    if kx:
        panels.append(("$k_x$ [–]", kx))
    if not panels:
        _note_figure(fig, view, what,
                     f"'{r.controller}' logs no tuned coefficients\n"
                     "(no channel coefficients, k_p or k_x with a finite value)")
        return
    view.title(fig, what)
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for p, (ax, (label, series)) in enumerate(zip(axes, panels)):
        for values, name, color in series:
            _line(ax, view.t, values, color=color, lw=1.0,
                  label=f"{name} ({_extremes(view.t, values)})")
        ax.set_ylabel(label)
        notes = _fit_scale(ax, np.concatenate([s[0] for s in series]), 10.0, label, "")
        view.time_axes(ax, last=p == len(panels) - 1, shade_label=p == 0)
        _note(ax, notes)
        _legend(ax)
    _arrange(fig)


def _extremes(t: np.ndarray, values: np.ndarray) -> str:
    """``min …, max … at t = …`` (a short peak is invisible on a long time axis)."""
    fin = np.isfinite(values)
    if not np.any(fin):
        return ""
    v = np.where(fin, values, np.nan)
    k = int(np.nanargmax(v))
    lo, hi = float(np.nanmin(v)), float(v[k])
    if np.isclose(lo, hi, rtol=1e-9, atol=1e-12):
        return f"constant {lo:.4g}"
    return f"min {lo:.4g}, max {hi:.4g} at t = {t[k]:.3g} s"


def _settling(t: np.ndarray, values: np.ndarray, band: float = 0.05) -> str:
    """When ``values`` first reaches 90 % of its final value, and when it last leaves ±``band``.

    Fig. 15's claim is that Θ̂ "completed the estimation within 2 s".
    """
    fin = np.flatnonzero(np.isfinite(values))
    if len(fin) < 2:
        return ""
    final = float(values[fin[-1]])
    scale = max(abs(final), 1e-12)
    reached = fin[np.abs(values[fin] - final) <= 0.1 * scale]
    outside = fin[np.abs(values[fin] - final) > band * scale]
    settled = fin[0] if not len(outside) else min(outside[-1] + 1, fin[-1])
    return (f"first within 10 % of its final {final:.4g} N·m at t = {t[reached[0]]:.3g} s, "
            f"within ±{100 * band:g} % from t = {t[settled]:.3g} s")


def _approximator(fig: Figure, view: _View) -> None:
    """Fig. 15: norm of the fuzzy approximator's weights Θ̂."""
    r = view.r
    what = "Fuzzy approximator estimate ‖Θ̂‖ (paper Fig. 15)"
    theta_norm = r.channels.get("theta_norm")
    if theta_norm is None or not np.any(np.isfinite(theta_norm)):
        _note_figure(fig, view, what,
                     f"no fuzzy approximator: '{r.controller}' logs no ‖Θ̂‖ (channel theta_norm)")
        return
    view.title(fig, what)
    ax = fig.add_subplot()
    _line(ax, view.t, theta_norm, color="C3", lw=1.2,
          label=r"$\|\hat\Theta\|$" + f" ({_extremes(view.t, theta_norm)})")
    ax.set_ylabel(r"$\|\hat\Theta\|$ [N·m]")
    fin = theta_norm[np.isfinite(theta_norm)]
    late = fin[len(fin) // 2:]
    typical = float(np.median(np.abs(late))) if late.size else 1.0
    settled = _settling(view.t, theta_norm)
    notes = [f"‖Θ‖ {settled}" if settled else ""]
    notes += _fit_scale(ax, theta_norm, max(typical, 1.0), "‖Θ‖", "N·m")
    view.time_axes(ax, last=True)
    _note(ax, notes)
    _legend(ax, loc="lower right")
    _arrange(fig)


def _other_channels(r: SimulationResult) -> list[str]:
    return [name for name in r.channels if name not in _DRAWN_CHANNELS]


def _channels(fig: Figure, view: _View) -> None:
    """Every other channel the controller declared, one panel each, with its unit."""
    r = view.r
    what = f"Other signals logged by '{r.controller}'"
    names = _other_channels(r)
    if not names:
        _note_figure(fig, view, what, f"'{r.controller}' logs no other channel")
        return
    view.title(fig, what)
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
    for p, (ax, name) in enumerate(zip(axes, names)):
        info = r.channel_info.get(name)
        values = np.asarray(r.channels[name], dtype=float).reshape(len(view.t), -1)
        labels = list(info.labels) if info is not None else []
        for i in range(values.shape[1]):
            part = labels[i] if i < len(labels) else (f"[{i}]" if values.shape[1] > 1 else "")
            _line(ax, view.t, values[:, i], lw=1.0, color=f"C{i % 10}",
                  label=f"{name}{' ' + part if part else ''}")
        unit = info.unit if info is not None else "?"
        ax.set_ylabel(f"{name} [{unit}]", fontsize=8)
        if info is not None:
            ax.set_title(info.doc, fontsize=8, loc="left")
        notes = _fit_scale(ax, values.ravel(), max(float(np.nanmedian(np.abs(values)))
                                                   if np.any(np.isfinite(values)) else 1.0,
                                                   1e-9), name, unit)
        view.time_axes(ax, last=p == len(names) - 1, shade_label=p == 0)
        _note(ax, notes)
        if values.shape[1] > 1 or p == 0:
            _legend(ax)
    _arrange(fig, hspace=0.45)


def _singularity(fig: Figure, view: _View) -> None:
    """s(q) on a log scale and the normalised distance ρ to every region."""
    r = view.r
    view.title(fig, "Singularity measure s(q) and distance to the singular regions")
    ax_s, ax_r = fig.subplots(2, 1, sharex=True, height_ratios=[1.2, 1])
    measure = (r.scenario.get("singularities") or {}).get("measure") or (
        "abs_det" if len(r.task_axes) == r.q.shape[1] else "sigma_min")
    m = len(r.task_axes)
    unit = {"abs_det": f"|det J| [m{_sup(m)}]", "sigma_min": "σ_min(J) [m]",
            "manipulability": f"Π σ_i(J) [m{_sup(m)}]"}.get(measure, measure)
    s = _finite(r.s)
    pos = s[s > 0]
    floor = float(pos.min()) * 1e-3 if pos.size else 1e-12
    _line(ax_s, view.t, np.where(s > 0, s, floor), color="C0", lw=1.0, label="s(q)")
    ax_s.set_yscale("log")
    ax_s.set_ylabel(f"s(q) = {unit}\n(J in m/rad)")
    notes = [] if not np.any(s == 0) else [f"s = 0 drawn at {floor:.2g}"]
    view.time_axes(ax_s, last=False)
    _note(ax_s, notes)
    _legend(ax_s, loc="lower right")
    ax_r.axhline(1.0, color="k", lw=0.8, ls="--", label="region boundary ρ = 1")
    for i, (kind, name) in enumerate(zip(r.region_kinds, r.region_names)):
        rho = _finite(r.rho[:, i])
        _line(ax_r, view.t, np.maximum(rho, 1e-3), lw=1.0, color=f"C{i + 1}",
              label=f"ρ, {kind} region {name}")
    if r.rho.shape[1]:
        ax_r.set_yscale("log")
    ax_r.set_ylabel("ρ (normalised\ndistance) [–]")
    view.time_axes(ax_r, last=True)
    _legend(ax_r, loc="upper right", ncols=2)
    _arrange(fig, left=1.1)


def _sup(m: int) -> str:
    return "" if m == 1 else str(m).translate(str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹"))


def _task_error(fig: Figure, view: _View) -> None:
    """Position error ‖p − p_d‖ along the task axes, with the RMSE window of the metrics."""
    r = view.r
    view.title(fig, "Task-space position error ‖p − p_d‖ (translation axes "
               f"{', '.join(view.axis_names) or '—'})")
    ax = fig.add_subplot()
    err_mm = 1e3 * np.linalg.norm((r.p - r.p_d) @ np.asarray(r.position_axes).T, axis=1)
    metrics = metrics_from_arrays(
        t=r.t, p=r.p, p_d=r.p_d, tau=r.tau, tau_cmd=r.tau_cmd, gravity=r.gravity, s=r.s,
        rho=r.rho, position_axes=r.position_axes, diverged=r.diverged)
    rmse = metrics["task_rmse_m"]
    # The window of metrics_from_arrays: t >= 5 s, or the whole run when it is shorter.
    window = view.t >= RMSE_WINDOW_START_S - 1e-9
    w0 = RMSE_WINDOW_START_S if np.any(window) else float(view.t[0]) if len(view.t) else 0.0
    w_name = f"t ≥ {RMSE_WINDOW_START_S:g} s" if np.any(window) else "whole run (< 5 s)"
    rmse_txt = "n/a (non-finite)" if rmse is None else f"{1e3 * rmse:.3g} mm"
    if len(view.t):
        ax.axvspan(w0, view.t[-1], color="tab:green", alpha=0.10, lw=0,
                   label=f"RMSE window ({w_name})")
    _line(ax, view.t, err_mm, color="C0", lw=1.0, label="‖p − p_d‖")
    if rmse is not None:
        ax.axhline(1e3 * rmse, color="tab:green", ls="--", lw=1,
                   label=f"RMSE over the window = {rmse_txt}")
    else:
        ax.plot([], [], ls="none", label=f"RMSE = {rmse_txt}")
    ax.set_ylabel("position error [mm]")
    notes = _fit_scale(ax, err_mm, 1000.0, "‖p − p_d‖", "mm")
    view.time_axes(ax, last=True)
    _note(ax, notes)
    _legend(ax)
    _arrange(fig)


# ----------------------------------------------------------------------------- task path
def _task_path(fig: Figure, view: _View) -> None:
    """Fig. 16: desired and actual tool path, the start, and the singular regions."""
    r = view.r
    axes_rows = np.asarray(r.position_axes, dtype=float)
    mp = axes_rows.shape[0]
    what = "Tool path in task space: desired and actual (paper Fig. 16)"
    if mp == 0:
        _note_figure(fig, view, what, "orientation-only task: no translation axes to draw")
        return
    c, c_d = view.coords, view.coords_d
    names = view.axis_names
    view.title(fig, what)
    if mp == 1:
        ax = fig.add_subplot()
        _line(ax, view.t, c_d[:, 0], color="k", ls="--", lw=1, label="desired")
        _line(ax, view.t, c[:, 0], color="C0", lw=1.2, label="actual")
        ax.set_ylabel(f"{names[0]} [m]")
        view.time_axes(ax, last=True)
        _legend(ax)
        _arrange(fig)
        return
    bands = view.bands
    if bands is not None:
        panels = ["overview", "path", "start"]
        pairs = [(0, 1)] * 3
    elif mp == 2:
        panels, pairs = ["path"], [(0, 1)]
    else:
        panels, pairs = ["path", "path"], [(0, 1), (0, 2)]
    axes = fig.subplots(1, len(pairs), squeeze=False)[0]
    for ax, kind, (a, b) in zip(axes, panels, pairs):
        if bands is not None:
            _draw_bands(ax, bands, legend=kind == "overview")
        _path(ax, c[:, [a, b]], c_d[:, [a, b]], view, r, legend=kind != "overview")
        ax.set_xlabel(f"{names[a]} [m]")
        ax.set_ylabel(f"{names[b]} [m]")
        ax.set_aspect("equal", adjustable="box")
        ax.grid(True, lw=0.3, alpha=0.6)
        if kind == "overview" and bands is not None:
            reach = bands["reach"]
            cx, cy = bands["center"]
            ax.set_xlim(cx - 1.1 * reach, cx + 1.1 * reach)
            ax.set_ylim(cy - 1.1 * reach, cy + 1.1 * reach)
            ax.set_title("whole workspace: singular regions", fontsize=9)
            _legend(ax, loc="lower left")
        elif kind == "start":
            half = 0.03
            x0, y0 = (c_d[0] if np.all(np.isfinite(c_d[0])) else (0.0, 0.0))
            ax.set_xlim(x0 - half, x0 + half)
            ax.set_ylim(y0 - half, y0 + half)
            ax.set_title(f"close-up: ±{100 * half:g} cm around the desired start", fontsize=9)
        else:
            _zoom(ax, np.vstack([c[:, [a, b]], c_d[:, [a, b]]]))
            if bands is not None:
                ax.set_title("zoom on the path", fontsize=9)
            _legend(ax)
            if bands is None:
                inside = int(np.sum(view.inside))
                _note(ax, [f"singular regions: the samples inside them (ρ < 1) are marked; "
                           f"{inside} of {len(view.t)} samples inside"])
    _arrange(fig, titled=bands is not None, left=0.8, wspace=0.25)


def _path(ax: Axes, c: np.ndarray, c_d: np.ndarray, view: _View, r: SimulationResult, *,
          legend: bool = True) -> None:
    """Desired and actual path, the samples inside each region, start and end markers."""

    def label(text: str) -> str | None:
        return text if legend else None

    stride = max(1, math.ceil(len(c) / (2 * MAX_POINTS)))
    keep = np.unique(np.r_[np.arange(0, len(c), stride), max(len(c) - 1, 0)])[: len(c)]
    ax.plot(c_d[keep, 0], c_d[keep, 1], color="k", ls="--", lw=1.0, label=label("desired path"))
    ax.plot(c[keep, 0], c[keep, 1], color="C0", lw=1.2, label=label("actual path"))
    for i, kind in enumerate(r.region_kinds):
        inside = r.rho[:, i] < 1.0
        if np.any(inside):
            pts = c[inside]
            pts = pts[:: max(1, math.ceil(len(pts) / MAX_POINTS))]
            ax.plot(pts[:, 0], pts[:, 1], ls="none", marker="o", ms=3, alpha=0.6,
                    color=_KIND_COLOR.get(kind, "tab:purple"),
                    label=label(f"samples inside {kind} region ({r.region_names[i]}): "
                                f"{int(inside.sum())}"))
    if len(c):
        ax.plot(*c_d[0], marker="x", ms=9, mew=2, color="k", ls="none",
                label=label("desired start"))
        ax.plot(*c[0], marker="o", ms=8, mfc="none", mew=2, color="tab:green", ls="none",
                label=label(f"start (t = {view.t[0]:g} s)"))
        last = np.flatnonzero(np.all(np.isfinite(c), axis=1))
        if len(last):
            ax.plot(*c[last[-1]], marker="s", ms=6, mfc="none", mew=1.5, color="C0",
                    ls="none", label=label(f"end (t = {view.t[last[-1]]:.3g} s)"))


def _zoom(ax: Axes, pts: np.ndarray) -> None:
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if not len(pts):
        return
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = np.maximum(0.15 * (hi - lo).max(), 0.03)
    center, half = 0.5 * (lo + hi), 0.5 * (hi - lo).max() + pad
    ax.set_xlim(center[0] - half, center[0] + half)
    ax.set_ylim(center[1] - half, center[1] + half)


def _planar_bands(r: SimulationResult, axes_rows: np.ndarray, margin: float) -> dict | None:
    """The regions of a planar task as bands of tool distance about the base (saved in the run).

    A joint-space region {ρ < 1} of a planar arm maps to the band of tool distances it
    reaches (the exoskeleton's |q2| < b: r(b) … l1 + l2). None when the run has no band.
    """
    bands = np.asarray(r.region_bands, dtype=float).reshape(-1, 2)
    if not len(bands) or not np.any(np.all(np.isfinite(bands), axis=1)):
        return None
    push = np.asarray(r.push_bands, dtype=float).reshape(-1, 2)
    center = np.asarray(r.base_point, dtype=float) @ axes_rows.T
    rows = []
    for i, (kind, name) in enumerate(zip(r.region_kinds, r.region_names)):
        if i >= len(bands) or not np.all(np.isfinite(bands[i])):
            continue
        lo, hi = (float(v) for v in bands[i])
        p_lo, p_hi = (float(v) for v in push[i]) if i < len(push) and np.all(
            np.isfinite(push[i])) else (lo, hi)
        radius = float(r.region_radii[i]) if i < len(r.region_radii) else math.nan
        rows.append({"kind": kind, "name": name, "r_in": lo, "r_out": hi, "push_in": p_lo,
                     "push_out": p_hi, "b": radius})
    if not rows:
        return None
    return {"center": center, "regions": rows, "reach": max(row["r_out"] for row in rows),
            "margin": margin}


def _draw_bands(ax: Axes, bands: dict, *, legend: bool) -> None:
    from matplotlib.patches import Circle, Wedge

    def label(text: str) -> str | None:
        return text if legend else None

    c = tuple(bands["center"])
    pushed = False
    for row in bands["regions"]:
        color = _KIND_COLOR.get(row["kind"], "tab:purple")
        width = row["r_out"] - row["r_in"]
        ax.add_patch(Wedge(c, row["r_out"], 0, 360, width=width, color=color, alpha=0.2, lw=0,
                           label=label(f"{row['kind']} region {row['name']} (b = "
                                       f"{row['b']:.3g} rad): {row['r_in']:.3g}–"
                                       f"{row['r_out']:.3g} m from the base")))
        for radius in (row["r_in"], row["r_out"]):
            ax.add_patch(Circle(c, radius, fill=False, color=color, lw=0.9))
        if bands["margin"] > 0:
            # The push band's edge that lies beyond the region (away from the set).
            for edge, region_edge in ((row["push_in"], row["r_in"]),
                                      (row["push_out"], row["r_out"])):
                if abs(edge - region_edge) > 1e-4:
                    ax.add_patch(Circle(c, edge, fill=False, color=color, lw=0.8, ls=":",
                                        label=None if pushed else label(
                                            "controller's push starts at "
                                            f"{1 + bands['margin']:g} b")))
                    pushed = True
    ax.plot(*c, marker="+", color="0.3", ms=8, ls="none", label=label("base (first joint)"))


# ----------------------------------------------------------------------------- registry
FIGURES: dict[str, tuple[Callable[[Figure, _View], None], Callable[[_View], tuple[float, float]]]]
FIGURES = {
    "joint_tracking.png": (_joint_tracking, _rows),
    "joint_errors.png": (_joint_errors, _rows),
    "torques.png": (_torques, _rows),
    "coefficients.png": (_coefficients, lambda v: (9.0, 7.0)),
    "approximator.png": (_approximator, lambda v: (9.0, 4.0)),
    "channels.png": (_channels, lambda v: (9.0, min(1.4 + 1.9 * max(
        len(_other_channels(v.r)), 1), 16.0))),
    "task_path.png": (_task_path, lambda v: (16.0, 6.2) if v.bands is not None
                      else (12.0, 6.4) if v.coords.shape[1] == 3 else (8.0, 7.0)),
    "singularity.png": (_singularity, lambda v: (9.0, 6.0)),
    "task_error.png": (_task_error, lambda v: (9.0, 4.2)),
}
"""File name -> (drawing function, figure size [in] of a view), in the order written."""
