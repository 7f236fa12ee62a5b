"""The ``--param NAME=VALUES`` grammar: text to typed grid values, and values back to text.

``--param K2=20:10,30:15`` is one swept parameter with two values: VALUES are separated by
commas, the components of a vector value by colons. Each value is typed by the scenario field
it sets (floats, ints, booleans, words, vectors); numbers go through
:func:`elregion.parsing.parse_number`, the one number parser of the command line. Ranges are
not checked here: a value out of range fails its grid point's runs, not the sweep.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

from elregion.config import ALIASES, Scenario
from elregion.exceptions import ConfigError
from elregion.parsing import parse_number

__all__ = ["GridParam", "format_value", "json_value", "parse_grid", "parse_param"]

_NULL_WORDS = ("null", "none")
# Scenario keys a sweep sets itself, per sample.
_RESERVED = {"seed": "each run's noise seed is drawn from the sweep seed: use --seed N "
                     "(and --samples N for several per setting)"}


@dataclass(frozen=True)
class GridParam:
    """One swept parameter.

    Attributes:
        name: As given on the command line (an alias such as ``b_E`` or a dotted key); also
            its CSV column.
        key: The dotted scenario key it sets (``regions.b_external``).
        values: The values in sweep order; numbers are floats (ints for integer fields),
            vectors tuples of floats, in the scenario's units.
    """

    name: str
    key: str
    values: tuple


def _leaf_fields() -> dict[str, dict]:
    """Every settable scenario key (dotted for nested sections) → its field metadata."""
    out: dict[str, dict] = {}
    defaults = Scenario()
    for f in fields(Scenario):
        if "kind" in f.metadata:
            out[f.name] = dict(f.metadata)
        else:
            for g in fields(getattr(defaults, f.name)):
                out[f"{f.name}.{g.name}"] = dict(g.metadata)
    return out


def _parse_token(token: str, meta: dict, where: str) -> Any:
    """One value of ``--param``, typed by its field's kind (ranges are checked later)."""
    kind = meta["kind"]
    text = token.strip()
    if not text:
        raise ConfigError(f"{where}: empty value (values are separated by single commas)")
    if text.lower() in _NULL_WORDS:
        if meta.get("nullable"):
            return None
        raise ConfigError(f"{where}: null is not allowed here ({meta['doc']})")
    if kind == "float":
        return float(parse_number(text, where))
    if kind == "int":
        value = parse_number(text, where)
        # 2.5 for an int field stays 2.5: the scenario's validation fails that setting's rows
        # with its own message instead of a silent rounding here.
        return int(value) if float(value).is_integer() else value
    if kind == "bool":
        if text.lower() not in ("true", "false"):
            raise ConfigError(f"{where}: expected true or false, got {token!r}")
        return text.lower() == "true"
    if kind == "str":
        return text
    if kind == "names":
        return tuple(part.strip() for part in text.split(":"))
    if kind in ("vector", "pair"):
        parts = text.split(":")
        values = tuple(float(parse_number(p, f"{where}[{i}]")) for i, p in enumerate(parts))
        return values if len(parts) > 1 else values[0]
    raise AssertionError(kind)  # pragma: no cover


def parse_param(text: str) -> GridParam:
    """Parse one ``--param NAME=VALUES``.

    VALUES are separated by commas; the components of a vector value by colons
    (``K2=20:10,30:15`` is ``[20, 10]`` then ``[30, 15]``); ``inf``, ``true``/``false``,
    ``null`` and plain words (for string fields) are understood.

    Args:
        text: ``NAME=VALUES``; NAME an alias of :data:`elregion.config.ALIASES` or a dotted
            scenario key.

    Returns:
        The parameter, its values typed by the field (not yet range-checked: a value out of
        range fails its grid point's runs, not the sweep).

    Raises:
        ConfigError: No ``=``, an unknown NAME, a section instead of a key, a key the sweep sets
            itself (``seed``), or VALUES that do not parse.
    """
    name, sep, values_text = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ConfigError(f"--param {text!r}: expected NAME=VALUES, e.g. b_E=0.2,0.26 or "
                          "K2=20:10,30:15")
    leaves = _leaf_fields()
    key = ALIASES.get(name, name)
    if key in _RESERVED:
        raise ConfigError(f"--param {name}: {_RESERVED[key]}")
    if key not in leaves:
        sections = {k.split(".")[0] for k in leaves if "." in k}
        if key in sections:
            raise ConfigError(f"--param {name}: {name!r} is a section; give one of its keys: "
                              + ", ".join(k for k in leaves if k.startswith(f"{key}.")))
        close = difflib.get_close_matches(key, [*ALIASES, *leaves], n=3, cutoff=0.6)
        hint = f"did you mean {' or '.join(close)}? " if close else ""
        raise ConfigError(f"--param {name}: unknown parameter {name!r}; {hint}use an alias "
                          f"({', '.join(ALIASES)}) or a dotted key such as afrbc.gamma, "
                          "plant.noise_q, duration (see elregion/config.py)")
    where = f"--param {name}"
    values = tuple(_parse_token(tok, leaves[key], where) for tok in values_text.split(","))
    return GridParam(name, key, values)


def parse_grid(texts: Sequence[str]) -> tuple[GridParam, ...]:
    """Parse every ``--param``; refuse one scenario key given twice (``K2`` and ``afrbc.K2``).

    Raises:
        ConfigError: As :func:`parse_param`, or a duplicate key.
    """
    grid = tuple(parse_param(t) for t in texts)
    seen: dict[str, str] = {}
    for p in grid:
        if p.key in seen:
            raise ConfigError(f"--param {p.name}: sets {p.key} like --param {seen[p.key]}; "
                              "give each parameter once")
        seen[p.key] = p.name
    return grid


def json_value(value: Any) -> Any:
    """A grid value as JSON-able data: tuples as lists, ±inf as the strings ``"inf"``/``"-inf"``."""
    if isinstance(value, (tuple, list)):
        return [json_value(v) for v in value]
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return value


def format_value(value: Any) -> str:
    """A grid value in ``--param`` syntax (vectors with colons, floats to 6 digits)."""
    if isinstance(value, (tuple, list)):
        return ":".join(format_value(v) for v in value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return "null" if value is None else str(value)
