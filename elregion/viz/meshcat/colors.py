"""Colours as the viewer takes them: one int ``0xRRGGBB``, checked once and shaded."""

from __future__ import annotations

import numpy as np

from elregion.exceptions import InvalidParameter

__all__ = ["color_int", "css_color", "shade"]

_EXPECTED = "an int 0xRRGGBB or three floats in [0, 1]"


def color_int(value: object, name: str) -> int:
    """An RGB colour as an int ``0xRRGGBB``.

    Args:
        value: An int ``0xRRGGBB`` or three floats in [0, 1] (red, green, blue).
        name: Name of the parameter, for the error message.

    Returns:
        The colour; each float channel is rounded to the nearest of 0..255.

    Raises:
        InvalidParameter: ``value`` is neither.
    """
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        if 0 <= int(value) <= 0xFFFFFF:
            return int(value)
        raise InvalidParameter(name, value, _EXPECTED)
    try:
        rgb = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidParameter(name, value, _EXPECTED) from e
    if rgb.shape != (3,) or not np.all((rgb >= 0) & (rgb <= 1)):
        raise InvalidParameter(name, value, _EXPECTED)
    r, g, b = (int(round(255 * c)) for c in rgb)
    return (r << 16) | (g << 8) | b


def shade(color: int, factor: float) -> int:
    """``color`` with each channel multiplied by ``factor`` (< 1 darkens), clipped to 255."""
    channels = [(color >> s) & 0xFF for s in (16, 8, 0)]
    r, g, b = (min(255, int(round(c * factor))) for c in channels)
    return (r << 16) | (g << 8) | b


def css_color(color: int) -> str:
    """``color`` as a CSS hex colour, ``#rrggbb``."""
    return f"#{color:06x}"
