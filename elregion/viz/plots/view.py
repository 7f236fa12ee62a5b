"""What every figure reads from a run, and the drawing helpers they share."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from elregion.simulation.loop import SimulationResult

__all__ = ["MAX_POINTS", "SYMLOG_FACTOR", "View", "typical_size", "unit_text"]

MAX_POINTS = 3000
"""Most points drawn per line (bucketed min/max of the samples)."""

SYMLOG_FACTOR = 50.0
"""An axis turns symmetric-log when its data exceed this many times their typical size."""

# Channels that have a figure of their own (the rest go to channels.png).
_DRAWN_CHANNELS = ("coefficients", "k_p", "k_x", "theta_norm", "theta")  # Θ̂: as ‖Θ̂‖

_KIND_COLOR = {"external": "tab:red", "internal": "tab:orange"}
_REGION_SHADE = dict(color="tab:red", alpha=0.22, lw=0)
_PUSH_SHADE = dict(color="tab:purple", alpha=0.07, lw=0)

# ----------------------------------------------------------------------------- shared view
class View:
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
        """The figure's title: what it shows, then the run's robot, controller and preset."""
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


def _rows(view: View, per_row: float = 1.7) -> tuple[float, float]:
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


def unit_text(unit: str | None) -> str:
    """A unit as axis labels show it: ``–`` for a dimensionless one (``"-"`` or empty)."""
    return "–" if unit in (None, "", "-", "–", "1") else unit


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
    """Switch to symlog when ``values`` exceed ``typical`` a lot; notes on what was done.

    A signal constant to rounding (a scale of 1 ± 1e-15) gets a range of ±5 % around its value,
    not matplotlib's offset notation ("1e-12+1" over ticks of −1, 0, 1).
    """
    v = np.asarray(values, dtype=float)
    notes = []
    bad = int(np.sum(~np.isfinite(v)))
    if bad:
        notes.append(f"{bad} non-finite sample(s) of {what} not drawn")
    finite = v[np.isfinite(v)]
    if finite.size and np.ptp(finite) <= 1e-9 * max(1.0, float(np.max(np.abs(finite)))):
        centre = float(np.mean(finite))
        pad = 0.05 * abs(centre) if centre != 0 else 1.0
        ax.set_ylim(centre - pad, centre + pad)
        return notes
    fin = np.abs(finite)
    if fin.size and typical > 0 and fin.max() > SYMLOG_FACTOR * typical:
        from elregion.viz.plots.ticks import use_symlog_ticks

        ax.set_yscale("symlog", linthresh=typical, linscale=2.5)  # room for the linear part
        use_symlog_ticks(ax.yaxis, typical)  # a few labelled decades, not one per decade
        unit = "" if unit in ("", "-", "–") else f" {unit}"
        notes.append(f"symlog axis (linear within ±{typical:.3g}{unit}): {what} reaches "
                     f"{fin.max():.3g}{unit}")
    return notes


def typical_size(values: np.ndarray, floor: float = 1e-12) -> float:
    """The median magnitude of the finite non-zero ``values`` (1 without any), at least ``floor``.

    A signal that is 0 most of the time (a push that acts only near a region) is sized by
    what it is when it acts, not by its zeros.
    """
    v = np.abs(np.asarray(values, dtype=float))
    v = v[np.isfinite(v) & (v > 0)]
    return max(float(np.median(v)), floor) if v.size else 1.0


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


def _note_figure(fig: Figure, view: View, what: str, message: str) -> None:
    view.title(fig, what)
    ax = fig.add_subplot()
    ax.set_axis_off()
    ax.text(0.5, 0.5, message, ha="center", va="center", fontsize=11, wrap=True,
            transform=ax.transAxes)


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
    rows: list[dict[str, Any]] = []
    reach = 0.0
    for i, (kind, name) in enumerate(zip(r.region_kinds, r.region_names)):
        if i >= len(bands) or not np.all(np.isfinite(bands[i])):
            continue
        lo, hi = (float(v) for v in bands[i])
        p_lo, p_hi = (float(v) for v in push[i]) if i < len(push) and np.all(
            np.isfinite(push[i])) else (lo, hi)
        radius = float(r.region_radii[i]) if i < len(r.region_radii) else math.nan
        rows.append({"kind": kind, "name": name, "r_in": lo, "r_out": hi, "push_in": p_lo,
                     "push_out": p_hi, "b": radius})
        reach = max(reach, hi)
    if not rows:
        return None
    return {"center": center, "regions": rows, "reach": reach,
            "margin": margin}

