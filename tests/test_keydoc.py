"""The key reference made from the schema (elregion.scenario.keydoc): every key, nothing made up."""

from __future__ import annotations

import re
from dataclasses import dataclass

import pytest

from elregion.scenario import registry
from elregion.scenario.config import leaf_fields
from elregion.scenario.keydoc import key_rows, keys_markdown, unit_of
from elregion.scenario.params import param


def _plain(cell: str) -> str:
    """A cell as a reader sees it: Markdown's escapes and HTML entities undone."""
    return re.sub(r"\\(.)", r"\1", cell.strip()).replace("&lt;", "<").replace("&gt;", ">")


def _table_rows(markdown: str, plain: bool = True) -> dict[str, list[str]]:
    """key → its cells, from the page's tables."""
    rows = {}
    for line in markdown.splitlines():
        m = re.match(r"\| `([^`]+)` \|(.*)\|$", line)
        if m:
            cells = re.split(r"(?<!\\)\|", m.group(2))
            rows[m.group(1)] = [_plain(c) if plain else c.strip() for c in cells]
    return rows


def test_every_leaf_key_is_on_the_page_once_with_its_doc() -> None:
    page = keys_markdown()
    rows = _table_rows(page)
    keys = leaf_fields()
    assert set(rows) == set(keys)
    assert len(re.findall(r"^\| `", page, re.M)) == len(keys)  # no key twice
    for key, meta in keys.items():
        assert rows[key][-1] == meta["doc"], key


def test_the_safety_section_and_its_keys_are_there() -> None:
    page = keys_markdown()
    assert "## `safety` {#safety}" in page
    for key in ("safety.torque_rate", "safety.hold_periods", "safety.on_invalid"):
        assert f"| `{key}` |" in page


def test_a_registered_controller_is_documented_by_declaring_its_parameters() -> None:
    @dataclass(frozen=True)
    class GripParams:
        force: float = param(5.0, "float", "grip force [N]", lo=0, hi=40)
        mode: str = param("soft", "str", "how it grips", choices=("soft", "hard"))
        count: int = 3  # a plain field: typed by its default

    registry.register_controller("grip_test", lambda ctx: None, params=GripParams)
    try:
        rows = _table_rows(keys_markdown())
        assert rows["grip_test.force"][:4] == ["number", "N", "`5`", "[0, 40]"]
        assert rows["grip_test.mode"][3] == "soft · hard"
        assert rows["grip_test.count"][:3] == ["integer", "", "`3`"]
    finally:
        registry._unregister("grip_test")
    assert "grip_test.force" not in _table_rows(keys_markdown())


@pytest.mark.parametrize(("key", "type_", "unit", "default", "bounds"), [
    ("duration", "number", "s", "`20`", "> 0"),
    ("mass_error", "number", "-", "`0`", "[-0.9, 10]"),
    ("regions.N", "integer", "", "`2`", "≥ 2; even"),
    ("afrbc.theta_max", "number, or null", "N·m", "`null`", "> 0; inf allowed"),
    ("regions.push_stiffness", "number", "-", "`1`", "> 0; inf allowed"),
    ("plant.engine", "text", "", "`pinocchio`", "pinocchio · mujoco"),
    ("afrbc.q_range", "[lo, hi], or null", "rad", "`null`", ""),
    ("regions.tuning_band", "[lo, hi]", "", "`[1, 1.05]`", ""),
    ("plant.substeps", "integer", "", "`1`", "[1, 100]"),
])
def test_a_row_reads_type_unit_default_and_bounds_from_the_declaration(
        key, type_, unit, default, bounds) -> None:
    row = _table_rows(keys_markdown())[key]
    assert row[:4] == [type_, unit, default, bounds]


def test_the_unit_is_the_first_bracket_without_a_comma() -> None:
    assert unit_of("[lo, hi] of the q sets [rad]") == "rad"
    assert unit_of("gain K2 of (42) [N·m·s/rad], one value (paper: [1.5, 1.2])") == "N·m·s/rad"
    assert unit_of("[t0, t1] when τ_e acts [s] (null: always)") == "s"
    assert unit_of("seed of the sensor noise") == ""
    assert unit_of("MuJoCo's (pip install 'elregion[mujoco]')") == ""
    assert unit_of("regularisation ε of (33) [(rad/s)²]") == "(rad/s)²"


def test_text_that_markdown_would_read_as_markup_is_escaped() -> None:
    row = _table_rows(keys_markdown(), plain=False)["safety.stuck_samples"]
    assert r"\|q̇\| &gt; stuck\_speed" in row[-1]  # pipes would split the table's cells


def test_rows_follow_the_schema_order() -> None:
    keys = [r.key for r in key_rows()]
    assert keys == list(leaf_fields())
