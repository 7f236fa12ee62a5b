"""Every scenario key as a table, made from the schema: the documentation's key reference.

The rows come from the declarations themselves — the fields of :class:`~elregion.scenario.config.
Scenario`, its nested sections and every registered controller's parameter section
(:func:`~elregion.scenario.registry.param_sections`), read with
:func:`~elregion.scenario.params.field_meta` — so a key is documented by declaring it. The site's
"Scenario keys" page is :func:`keys_markdown`, written at build time (``docs/hooks.py``).
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from typing import Any

from elregion.scenario.config import _NESTED, Scenario
from elregion.scenario.params import field_meta
from elregion.scenario.registry import _REGISTRY, param_sections

__all__ = ["KeyRow", "key_rows", "keys_markdown", "unit_of"]

_KINDS = {
    "float": "number",
    "int": "integer",
    "bool": "true / false",
    "str": "text",
    "vector": "number (or one per joint)",
    "pair": "[lo, hi]",
    "point": "list of coordinates",
    "names": "list of names",
}


@dataclass(frozen=True)
class KeyRow:
    """One settable key of a scenario, as the key reference shows it.

    Attributes:
        key: The dotted key (``duration``, ``afrbc.gamma``), as YAML nests it and ``--set``
            takes it.
        section: Its section (``""`` for the top level).
        type: What it takes, in words (``number``, ``true / false``, ``… or null``).
        unit: Its unit, read from the doc's brackets (``rad``, ``N·m``, ``-``), or ``""``.
        default: Its default as YAML writes it (``null``, ``inf``, ``[1.0, 1.05]``).
        bounds: Its range or choices in words, or ``""``.
        doc: What it does (the declaration's ``doc``).
    """

    key: str
    section: str
    type: str
    unit: str
    default: str
    bounds: str
    doc: str


def unit_of(doc: str) -> str:
    """The unit of a parameter: the first bracketed group of its doc without a comma.

    ``"[lo, hi] of the q sets [rad]"`` → ``rad``; ``"seed of the sensor noise"`` → ``""``; a
    bracket glued to a word (``elregion[mujoco]``, an extra's name) is no unit.
    """
    for group in re.findall(r"(?:^|(?<=\s))\[([^\[\]]*)\]", doc):
        if "," not in group and group.strip():
            return group.strip()
    return ""


def _number(x: float) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.6g}"


def _value(v: Any) -> str:
    """A default as YAML writes it."""
    if v is None:
        return "null"
    if isinstance(v, (bool, int, float)):
        return _number(v)
    if isinstance(v, str):
        return v
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_value(x)}" for k, x in v.items()) + "}"
    return repr(v)


def _default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None


def _bounds(meta: dict) -> str:
    parts = []
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and hi is not None:
        left = "(" if meta.get("lo_open") else "["
        parts.append(f"{left}{_number(lo)}, {_number(hi)}]")
    elif lo is not None:
        parts.append(f"{'>' if meta.get('lo_open') else '≥'} {_number(lo)}")
    elif hi is not None:
        parts.append(f"≤ {_number(hi)}")
    if meta.get("even"):
        parts.append("even")
    if meta.get("choices"):
        parts.append(" · ".join(str(c) for c in meta["choices"]))
    if meta.get("inf"):
        parts.append("inf allowed")
    return "; ".join(parts)


def _type(meta: dict) -> str:
    kind = _KINDS.get(meta["kind"], meta["kind"])
    return f"{kind}, or null" if meta.get("nullable") else kind


def _row(key: str, section: str, f: dataclasses.Field) -> KeyRow:
    meta = field_meta(f)
    doc = str(meta.get("doc") or f.name)
    return KeyRow(key=key, section=section, type=_type(meta), unit=unit_of(doc),
                  default=_value(_default(f)), bounds=_bounds(meta), doc=doc)


def _sections() -> dict[str, type]:
    return {**_NESTED, **param_sections()}


def key_rows() -> list[KeyRow]:
    """Every settable key, in the order of the schema: the top level, then each section.

    The same keys as :func:`elregion.scenario.config.leaf_fields`, with what a reader needs.
    """
    rows = [_row(f.name, "", f) for f in dataclasses.fields(Scenario)
            if f.name != "sections" and f.name not in _NESTED]
    for name, cls in _sections().items():
        rows += [_row(f"{name}.{f.name}", name, f) for f in dataclasses.fields(cls)]
    return rows


_ESCAPE = str.maketrans({"|": r"\|", "*": r"\*", "_": r"\_", "<": "&lt;", ">": "&gt;",
                         "[": r"\[", "]": r"\]", "`": r"\`", "\\": "\\\\"})


def _text(s: str) -> str:
    return s.translate(_ESCAPE)


def _code(s: str) -> str:
    return f"`{s}`" if s else ""


def _readers(section: str) -> list[str]:
    """The registered controllers that read a controller section."""
    return [name for name, spec in _REGISTRY.items()
            if (spec.param_section or name) == section and spec.params is not None]


def _summary(cls: type) -> str:
    doc = (cls.__doc__ or "").strip()
    return doc.split("\n\n")[0].replace("\n", " ") if doc else ""


def keys_markdown() -> str:
    """The key reference page, as Markdown.

    One table per section; every key with its type, unit, default, bounds or choices and what
    it does.
    """
    rows = key_rows()
    sections = _sections()
    out = [
        "# Scenario keys",
        "",
        "Every key a scenario file (YAML), a preset, `--set KEY=VALUE` or "
        "`elregion.apply_overrides` takes, made from the declarations in "
        "`elregion/scenario/params.py`, `elregion/scenario/config.py` and the parameter classes "
        "of the registered controllers when this site was built: a new key is documented by "
        "declaring it. Dotted keys nest in YAML (`afrbc.gamma` is `gamma:` under `afrbc:`).",
        "",
        "The defaults are the declarations'. A bundled configuration (`configs/*.yaml`, "
        "`--config NAME`) and its presets set many of them differently: `elregion simulate "
        "--json -` runs one, and `elregion.load_scenario(NAME, PRESET)` returns the scenario with "
        "every value it resolved. Units are SI; `[-]` is dimensionless. A `vector` takes one "
        "value for every joint or one per joint (`--set plant.viscous=0.05:0.02`). A bad value "
        "is refused before anything runs, with the valid range or choices "
        "(`ConfigError`, exit 2).",
        "",
        f"{len(rows)} keys in {len(sections) + 1} sections: "
        + ", ".join(["[top level](#top-level)"]
                    + [f"[`{name}`](#{name})" for name in sections])
        + ".",
        "",
    ]
    header = ["| key | type | unit | default | bounds / choices | what it does |",
              "| --- | --- | --- | --- | --- | --- |"]
    titles = {"": ("Top level", _summary(Scenario))}
    for name, cls in sections.items():
        line = _summary(cls)
        readers = _readers(name)
        if readers:
            line += f" Read by: {', '.join(f'`{r}`' for r in readers)}."
        titles[name] = (name, line)
    for section, (title, line) in titles.items():
        out += ["", f"## {title} {{#top-level}}" if not section else f"## `{title}` {{#{title}}}",
                ""]
        if line:
            out += [_text(line), ""]
        out += header
        for r in rows:
            if r.section == section:
                out.append("| " + " | ".join([
                    _code(r.key), _text(r.type), _text(r.unit), _code(r.default),
                    _text(r.bounds), _text(r.doc)]) + " |")
    return "\n".join(out) + "\n"
