"""The time-series figures: joints, torques, coefficients, Θ̂, other channels, s(q), error."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from elregion.simulation.loop import SimulationResult

from elregion.simulation.metrics import window_start
from elregion.viz.plots.names import channel_name
from elregion.viz.plots.view import (
    _DRAWN_CHANNELS,
    View,
    _arrange,
    _figure_legend,
    _finite,
    _fit_scale,
    _legend,
    _line,
    _note,
    _note_figure,
    typical_size,
)


def _rows(view: View, per_row: float = 1.7) -> tuple[float, float]:
    return 9.0, 1.2 + per_row * view.n


def _joint_tracking(fig: Figure, view: View) -> None:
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


def _joint_errors(fig: Figure, view: View) -> None:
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


def _torques(fig: Figure, view: View) -> None:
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


def _coefficients(fig: Figure, view: View) -> None:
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


def _approximator(fig: Figure, view: View) -> None:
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


def _channels(fig: Figure, view: View) -> None:
    """Every other channel the controller declared, one panel each, named in words with its unit.

    The panel's title is the channel's name in words with the paper's symbol
    (:func:`~elregion.viz.plots.names.channel_name`), its y axis the symbol and the unit.
    """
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
        called = channel_name(name, info)
        values = np.asarray(r.channels[name], dtype=float).reshape(len(view.t), -1)
        labels = list(info.labels) if info is not None else []
        short = called.label
        for i in range(values.shape[1]):
            part = labels[i] if i < len(labels) else (f"[{i}]" if values.shape[1] > 1 else "")
            _line(ax, view.t, values[:, i], lw=1.0, color=f"C{i % 10}",
                  label=f"{short} ({part})" if part else short)
        ax.set_ylabel(called.axis_label, fontsize=8)
        ax.set_title(called.title, fontsize=8.5, loc="left")
        ax.yaxis.set_offset_position("right")  # a "1e7" of the ticks, clear of the title
        notes = _fit_scale(ax, values.ravel(), typical_size(values, 1e-9), short, called.unit)
        view.time_axes(ax, last=p == len(names) - 1, shade_label=p == 0)
        _note(ax, notes)
        if values.shape[1] > 1 or p == 0:
            _legend(ax)
    _arrange(fig, hspace=0.5)


def _singularity(fig: Figure, view: View) -> None:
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


def _task_error(fig: Figure, view: View) -> None:
    """Position error ‖p − p_d‖ along the task axes, with the RMSE window of the metrics."""
    r = view.r
    view.title(fig, "Task-space position error ‖p − p_d‖ (translation axes "
               f"{', '.join(view.axis_names) or '—'})")
    ax = fig.add_subplot()
    err_mm = 1e3 * np.linalg.norm((r.p - r.p_d) @ np.asarray(r.position_axes).T, axis=1)
    rmse = r.metrics()["task_rmse_m"]  # of every sample, if the logs kept only some
    # The window of the metrics: t ≥ 5 s, or the second half of a run shorter than 10 s.
    w0 = window_start(view.t)
    w_name = f"t ≥ {w0:.3g} s"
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

