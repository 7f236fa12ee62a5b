"""The paper's result figures (Sec. V, Figs. 7–16) drawn from one :class:`SimulationResult`.

:func:`plot_run` only reads the result: every number drawn is a logged array or is computed by
:mod:`elregion.simulation.metrics`. One PNG per concept:

================================  ========================================================
``joint_tracking.png``            q and q_d per joint (Figs. 7–8), time inside a region shaded
``joint_errors.png``              q − q_d per joint (Fig. 11)
``torques.png``                   applied τ, commanded τ_cmd where it differs, ±limit (Fig. 12)
``coefficients.png``              tuned β, η, k_p, k_x (Figs. 13–14)
``approximator.png``              ‖Θ̂‖ of the fuzzy approximator (Fig. 15)
``channels.png``                  every other signal the controller logged, one panel each,
                                  named in words with the paper's symbol (:mod:`.names`)
``task_path.png``                 desired and actual tool path with the singular regions (Fig. 16)
``singularity.png``               s(q) on a log scale and ρ of every region
``task_error.png``                ‖p − p_d‖ with the RMSE window of
:mod:`elregion.simulation.metrics`
================================  ========================================================

Runs that blow up (the ``paper`` preset commands ~10⁷ N·m) stay readable: an axis whose data
exceed their typical size by more than :data:`SYMLOG_FACTOR` switches to a symmetric-log scale
and says so in a note, with as many labelled decades as the panel has room for
(:mod:`.ticks`); non-finite samples are left out, with a note. Time plots shade the
time inside a singular region (ρ < 1) and, for region controllers, the band
1 ≤ ρ < 1 + ``push_margin`` where the controller already pushes. Long series are reduced
to about :data:`MAX_POINTS` points per line by keeping each bucket's minimum and maximum (and
its first non-finite sample), so spikes and gaps survive the reduction.

The controller's signals are read by channel name (``coefficients``, ``k_p``, ``k_x``,
``theta_norm``; :attr:`SimulationResult.channels`): a figure whose channels a run lacks says so,
and ``channels.png`` draws whatever else a controller logs, with the units it declared (a
channel :data:`~elregion.viz.plots.names.CHANNEL_NAMES` does not name is titled by its declared
description). The
singular regions of a planar task are drawn as the bands of tool distance the run saved
(``region_bands``, ``push_bands``), not from any robot's constants.

matplotlib is imported only when :func:`plot_run` runs, and the figures are drawn with the
object API on an Agg canvas (no pyplot, no global backend state).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from elregion.exceptions import InvalidOutputPath
from elregion.io import atomic_path, check_output_path
from elregion.viz.plots.task_path import _task_path
from elregion.viz.plots.timeseries import (
    _approximator,
    _channels,
    _coefficients,
    _joint_errors,
    _joint_tracking,
    _other_channels,
    _rows,
    _singularity,
    _task_error,
    _torques,
)
from elregion.viz.plots.view import MAX_POINTS, SYMLOG_FACTOR, View

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from elregion.simulation.loop import SimulationResult

__all__ = ["FIGURES", "MAX_POINTS", "SYMLOG_FACTOR", "View", "plot_run"]

DPI = 110


def plot_run(result: SimulationResult, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write the paper's result figures of one run as PNGs in ``out_dir``.

    The folder is created if its parent exists; each file is written atomically (a failed plot
    leaves no partial PNG behind). See the module docstring for the files.

    Args:
        result: The run, from :func:`elregion.simulation.loop.simulate` or
            :func:`elregion.simulation.runfile.load_result`.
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
    view = View(result)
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


# ----------------------------------------------------------------------------- registry
FIGURES: dict[str, tuple[Callable[[Figure, View], None], Callable[[View], tuple[float, float]]]]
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
