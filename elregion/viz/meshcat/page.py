"""The static HTML page: meshcat's viewer page with a title and a legend, written atomically.

The page is self-contained: the viewer's JavaScript and the scene are embedded by meshcat, and
the legend is plain HTML and CSS, so the file opens offline and fetches nothing.
"""

from __future__ import annotations

import html
from pathlib import Path

from elregion.exceptions import InvalidOutputPath
from elregion.io import atomic_path
from elregion.viz.meshcat.colors import color_int, css_color, shade
from elregion.viz.meshcat.regions import RegionShape, RegionTrace
from elregion.viz.meshcat.scene import ACTUAL_PATH_COLOR, DESIRED_PATH_COLOR

__all__ = ["finish_page", "write_page"]


def finish_page(
    page: str,
    title: str,
    has_actual: bool,
    has_desired: bool,
    regions: list[RegionShape | RegionTrace],
) -> str:
    """Set the page title and add a legend overlay in the top-left corner.

    Args:
        page: The page meshcat's ``static_html()`` returned.
        title: Page title and legend heading (escaped here).
        has_actual: Whether an actual tool path is drawn (a solid line in the legend).
        has_desired: Whether a desired path is drawn (a dashed line).
        regions: The regions drawn, each a swatch of its colour with its label.

    Returns:
        The page with its title and legend.
    """
    esc = html.escape(title)
    page = page.replace("<title>MeshCat</title>", f"<title>{esc}</title>", 1)
    rows = []

    def row(swatch: str, text: str) -> None:
        rows.append(f'<div><span style="{swatch}"></span> {html.escape(text)}</div>')

    line = "display:inline-block;width:22px;height:0;vertical-align:middle;border-top:2px "
    if has_actual:
        row(line + f"solid {css_color(ACTUAL_PATH_COLOR)}", "tool path")
    if has_desired:
        row(line + f"dashed {css_color(DESIRED_PATH_COLOR)}", "desired path")
    for region in regions:
        color = color_int(region.color, "color")
        box = (
            "display:inline-block;width:20px;height:10px;vertical-align:middle;"
            f"background:{css_color(color)};opacity:{max(region.opacity, 0.35):.2f};"
            f"border:1px solid {css_color(shade(color, 0.7))}"
        )
        row(box, region.label)
    legend = (
        '<div id="elregion-legend" style="position:absolute;left:8px;top:8px;z-index:10;'
        "font:12px/1.5 sans-serif;color:#222;background:rgba(255,255,255,0.75);"
        f'padding:6px 9px;border-radius:4px;pointer-events:none"><b>{esc}</b>{"".join(rows)}</div>'
    )
    end = page.rfind("</body>")  # the last one: the viewer's script may contain the string
    return page[:end] + legend + page[end:] if end >= 0 else page + legend


def write_page(out: Path, page: str) -> None:
    """Write ``page`` to ``out`` as UTF-8, atomically (:func:`elregion.io.atomic_path`).

    A failure leaves ``out`` as it was and no temporary file behind.

    Raises:
        InvalidOutputPath: The file cannot be written (folder gone, disk full, ...).
    """
    try:
        with atomic_path(out) as tmp:
            tmp.write_bytes(page.encode("utf-8"))
    except OSError as e:
        raise InvalidOutputPath(f"cannot write {out}: {e.strerror or e}") from e
