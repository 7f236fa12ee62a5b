"""Input-output surfaces of the fuzzy tuners, like the paper's Figs. 1 and 3.

matplotlib is optional (``pip install 'matplotlib>=3.7'``) and imported only when a plot is drawn;
the figure is rendered with the Agg canvas, without pyplot, so no global backend state changes.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from elregion import fuzzy
from elregion.exceptions import InvalidOutputPath, InvalidParameter

__all__ = ["SURFACES", "plot_fuzzy_surface"]

# name -> (system, x label, y label, z label, title)
SURFACES: dict[str, tuple[fuzzy.RuleBase, str, str, str, str]] = {
    "table_i": (
        fuzzy.table_i_system, "$q_2$ [rad]", r"$\dot q_2$ [rad/s]",
        r"$\beta_2$, output coefficient [-]", "External singularity (Table I)",
    ),
    "table_ii": (
        fuzzy.table_ii_system, "$q_2$ [rad]", r"$\dot q_2$ [rad/s]",
        r"$\eta_2$, output coefficient [-]", "Internal singularity (Table II)",
    ),
    "kp": (
        fuzzy.kp_system, "$e$ [m]", r"$\dot e$ [m/s]",
        "$k_p$, output coefficient [-]", "Task-prioritised region ($k_p$)",
    ),
    "kx": (
        fuzzy.kx_system, "$e$ [m]", r"$\dot e$ [m/s]",
        "$k_x$, output coefficient [-]", "Internal task-space singular region ($k_x$)",
    ),
}
"""The systems :func:`plot_fuzzy_surface` knows, with their axis labels and titles."""


def plot_fuzzy_surface(system_name: str, out_path: str | os.PathLike[str]) -> None:
    """Draw the input-output surface of a fuzzy tuner as a PNG.

    The surface is evaluated on a 121 x 121 grid over both input universes. The file is written
    atomically: rendered to a temporary file in the target folder, then renamed onto
    ``out_path``; a failed plot leaves no file behind.

    Args:
        system_name: One of ``"table_i"``, ``"table_ii"``, ``"kp"``, ``"kx"``.
        out_path: Path of the PNG to write (its folder must exist).

    Raises:
        InvalidParameter: If ``system_name`` is unknown.
        InvalidOutputPath: If the folder of ``out_path`` does not exist or is not writable.
        ImportError: If matplotlib is not installed.
    """
    if system_name not in SURFACES:
        raise InvalidParameter("system_name", system_name, f"one of {', '.join(SURFACES)}")
    target = Path(out_path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise InvalidOutputPath(f"cannot write {str(target)!r}: folder {str(folder)!r} is missing")
    if not os.access(folder, os.W_OK):
        raise InvalidOutputPath(
            f"cannot write {str(target)!r}: folder {str(folder)!r} is not writable"
        )
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the 3-D projection)
    except ImportError as e:
        raise ImportError(
            "plot_fuzzy_surface needs matplotlib: pip install 'matplotlib>=3.7'"
        ) from e

    system, xlabel, ylabel, zlabel, title = SURFACES[system_name]
    (x_lo, x_hi), (y_lo, y_hi) = (v.universe for v in system.inputs)
    x, y = np.meshgrid(np.linspace(x_lo, x_hi, 121), np.linspace(y_lo, y_hi, 121))
    z = system(x, y)

    fig = Figure(figsize=(7.0, 5.5), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(x, y, z, cmap="viridis", rstride=2, cstride=2, linewidth=0.2,
                    edgecolor="k", antialiased=True)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_zlabel(zlabel)
    ax.set_zlim(float(system.consequent_values.min()), float(system.consequent_values.max()))
    ax.set_title(title)
    ax.view_init(elev=28.0, azim=-125.0)
    fig.tight_layout()

    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fig.savefig(fh, format="png")
        # mkstemp creates the file 0600; give the PNG the usual permissions.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
