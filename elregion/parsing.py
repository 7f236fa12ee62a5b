"""The one parser of numbers typed by a user: command-line options, ``--param``, ``--set``.

Text becomes a number here and nowhere else, so every entry point accepts and refuses the same
things: decimal and exponent notation (``0.02``, ``1e-3``), ``inf``/``-inf`` where a field allows
it, never NaN. :func:`parse_number` raises :class:`~elregion.exceptions.ConfigError` (exit
code 2 from the CLI); the ``argparse`` adapters (:func:`number`, :func:`whole_number`,
:func:`number_list`) turn that into an argparse error, one line with the option's name.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from elregion.exceptions import ConfigError

__all__ = ["exact", "finite_number", "number", "number_list", "parse_number", "whole_number"]


def exact(value: float) -> str:
    """A limit or count as its exact figure: ``10000000``, not ``1e+07``; ``0.001``; ``inf``.

    A float within a few ulps of a whole number is that number (``1e4 / 1e-3`` is 10000000, not
    9999999.999999998); any other float is written with 12 significant digits.
    """
    v = float(value)
    if not math.isfinite(v):
        return str(v)
    whole = round(v)
    if abs(v - whole) <= 4 * math.ulp(v) and abs(whole) < 2**63:
        return str(int(whole))
    return f"{v:.12g}"

def finite_number(value: object) -> float | None:
    """A stored value (a metric of a JSON or CSV row) as a finite float, else None.

    None, a bool, text that is not a number, NaN and ±inf are all None: a metric that is missing
    or was not measured, never a number a comparison could use.
    """
    if value is None or isinstance(value, bool):
        return None
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


_INF_WORDS = {"inf": math.inf, "+inf": math.inf, ".inf": math.inf, "-inf": -math.inf,
              "-.inf": -math.inf, "infinity": math.inf, "-infinity": -math.inf}


def parse_number(text: str, where: str, *, integer: bool = False, finite: bool = False,
                 minimum: float | None = None, maximum: float | None = None) -> float | int:
    """A number from ``text``: an int when it is written as one, else a float.

    Args:
        text: The user's text (surrounding spaces ignored).
        where: What is being parsed, for the message (``--q0``, ``--param b_E``).
        integer: Require a whole number (``3`` or ``3.0``; returned as int).
        finite: Refuse ``inf``.
        minimum: Inclusive lower bound.
        maximum: Inclusive upper bound.

    Raises:
        ConfigError: Not a number, NaN, not whole, infinite or out of bounds.
    """
    raw = text.strip()
    low = raw.lower()
    value: float | int
    if low in _INF_WORDS:
        value = _INF_WORDS[low]
    else:
        try:
            value = int(raw)
        except ValueError:
            try:
                value = float(raw)
            except ValueError:
                raise ConfigError(f"{where}: {_short(text)} is not a number") from None
    if isinstance(value, float) and math.isnan(value):
        raise ConfigError(f"{where}: NaN is not a valid value")
    if integer:
        if not (isinstance(value, int) or value.is_integer()):
            raise ConfigError(f"{where}: expected a whole number, got {_short(text)}")
        value = int(value)
    elif finite and not math.isfinite(value):
        raise ConfigError(f"{where}: expected a finite number, got {_short(text)}")
    if minimum is not None and value < minimum:
        raise ConfigError(f"{where}: expected a number >= {exact(minimum)}, got {_short(text)}")
    if maximum is not None and value > maximum:
        raise ConfigError(f"{where}: expected a number <= {exact(maximum)}, got {_short(text)}")
    return value


def _short(text: str, limit: int = 40) -> str:
    return repr(text if len(text) <= limit else text[: limit - 1] + "…")


def _argparse_type(parse: Callable[[str], object], name: str) -> Callable[[str], object]:
    def convert(text: str) -> object:
        try:
            return parse(text)
        except ConfigError as e:
            # argparse prefixes "argument --x:"; drop our own "where: " prefix.
            raise argparse.ArgumentTypeError(str(e).split(": ", 1)[-1]) from None

    convert.__name__ = name  # argparse names the type in "invalid <name> value"
    return convert


def number(*, finite: bool = True, minimum: float | None = None,
           maximum: float | None = None) -> Callable[[str], object]:
    """An argparse type: a float (finite unless asked), optionally bounded."""
    return _argparse_type(lambda s: float(parse_number(s, "value", finite=finite,
                                                       minimum=minimum, maximum=maximum)),
                          "number")


def whole_number(minimum: int | None = None,
                 maximum: int | None = None) -> Callable[[str], object]:
    """An argparse type: an integer, optionally bounded."""
    return _argparse_type(lambda s: parse_number(s, "value", integer=True, minimum=minimum,
                                                 maximum=maximum), "whole number")


def number_list(*, finite: bool = True) -> Callable[[str], object]:
    """An argparse type: comma-separated numbers such as ``-0.5,0.05`` (at least one)."""

    def parse(text: str) -> list[float]:
        parts = text.replace(" ", "").split(",")
        try:
            if not text.strip() or any(p == "" for p in parts):
                raise ConfigError("empty")
            return [float(parse_number(p, "value", finite=finite)) for p in parts]
        except ConfigError:
            raise ConfigError(f"value: expected comma-separated numbers such as -0.5,0.05, "
                              f"got {_short(text)}") from None

    return _argparse_type(parse, "number list")
