"""Tests of elregion.fuzzy.tables: Tables I/II verbatim and the designed k_p and k_x systems.

An independent implementation (simpful's Sugeno inference) is the oracle for the centre average.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import simpful as sf
from hypothesis import given

from elregion import fuzzy
from elregion.fuzzy import (
    RegionTuner,
    kp_system,
    kx_system,
    table_i_system,
    table_ii_system,
)
from tests.test_fuzzy import (
    DQ2_CENTRES,
    DQ2_LABELS,
    FIVE,
    HYPO,
    KP_TABLE,
    KX_TABLE,
    OUT,
    PI,
    Q2_CENTRES,
    Q2_LABELS,
    SEED,
    TABLE_I,
    TABLE_II,
    finite,
)

# ------------------------------------------------------------------------------------------
# Tables I and II
# ------------------------------------------------------------------------------------------


def test_module_tables_are_verbatim():
    assert [list(r) for r in fuzzy.TABLE_I] == TABLE_I
    assert [list(r) for r in fuzzy.TABLE_II] == TABLE_II
    assert [list(r) for r in fuzzy.KP_TABLE] == KP_TABLE
    assert [list(r) for r in fuzzy.KX_TABLE] == KX_TABLE
    for system in (table_i_system, table_ii_system):
        assert system.inputs[0].universe == (-PI, PI)
        assert system.inputs[1].universe == (-1.0, 1.0)
        assert system.inputs[1].labels == tuple(DQ2_LABELS)
        assert system.output.labels == tuple(OUT) and system.output.centres == tuple(OUT.values())
        assert system.rule_count == 35 and system.inference == "product"
    assert table_i_system.consequent("PS", "NH") == "MA"
    assert table_ii_system.consequent("PB", "PL") == "BA"


def test_table_i_examples_from_the_brief():
    assert table_i_system(0.0, 0.0) == pytest.approx(7.0, abs=1e-12)
    assert table_i_system(PI / 3, 1.0) == pytest.approx(1.0, abs=1e-12)
    assert table_i_system(0.0, -1.0) == pytest.approx(10.0, abs=1e-12)


def test_table_i_between_centres_by_hand():
    # q2 = π/6 is halfway between ZO and PS, q̇2 = 0 is the ZO set: rules (ZO, ZO) -> MA and
    # (PS, ZO) -> SA each fire with 0.5, so β = (7 + 4) / 2.
    assert table_i_system(PI / 6, 0.0) == pytest.approx((OUT["MA"] + OUT["SA"]) / 2, abs=1e-12)
    # q2 = π/12 (the paper's region radius): ZO 0.75, PS 0.25 -> 0.75·7 + 0.25·4
    assert table_i_system(PI / 12, 0.0) == pytest.approx(0.75 * 7 + 0.25 * 4, abs=1e-12)
    # four cells: (ZO,NH)=BA, (ZO,NL)=MA, (PS,NH)=MA, (PS,NL)=MA with weights 1/4 each
    assert table_i_system(PI / 6, -0.75) == pytest.approx((10 + 7 + 7 + 7) / 4, abs=1e-12)
    # weights q2: ZO .75 PS .25; q̇2 NH .75 NL .25 -> product weights .5625 .1875 .1875 .0625
    expected = 0.5625 * 10 + 0.1875 * 7 + 0.1875 * 7 + 0.0625 * 7
    assert table_i_system(PI / 12, -0.875) == pytest.approx(expected, abs=1e-12)
    # Table II, halfway between PM and PB at q̇2 = PL: (PM, PL)=SA, (PB, PL)=BA
    assert table_ii_system(5 * PI / 6, 0.5) == pytest.approx((4 + 10) / 2, abs=1e-12)


@pytest.mark.parametrize(("system", "table"), [(table_i_system, TABLE_I),
                                               (table_ii_system, TABLE_II)])
@pytest.mark.parametrize("row", range(5))
@pytest.mark.parametrize("col", range(7))
def test_tables_at_all_35_centres(system, table, row, col):
    y = system(Q2_CENTRES[col], DQ2_CENTRES[row])
    assert y == pytest.approx(OUT[table[row][col]], abs=1e-12)


def test_table_i_and_ii_are_point_symmetric():
    # Tables I and II are symmetric under (q2, q̇2) -> (-q2, -q̇2): cell (PS, NH) = (NS, PH), ...
    for table in (TABLE_I, TABLE_II):
        assert [row[::-1] for row in table[::-1]] == table
    rng = np.random.default_rng(SEED)
    q, dq = rng.uniform(-PI, PI, 300), rng.uniform(-1, 1, 300)
    np.testing.assert_allclose(table_i_system(q, dq), table_i_system(-q, -dq), atol=1e-12)
    np.testing.assert_allclose(table_ii_system(q, dq), table_ii_system(-q, -dq), atol=1e-12)


# ------------------------------------------------------------------------------------------
# independent oracle: simpful's Sugeno inference with crisp consequents
# ------------------------------------------------------------------------------------------


def _tri_sets(centres):
    gap_lo, gap_hi = centres[1] - centres[0], centres[-1] - centres[-2]
    feet = [centres[0] - gap_lo, *centres, centres[-1] + gap_hi]
    return [sf.Triangular_MF(feet[k], feet[k + 1], feet[k + 2]) for k in range(len(centres))]


def _gauss_sets(centres, width):
    # simpful's Gaussian is exp(-(x - mu)² / (2 s²)); ours exp(-((x - c) / width)²)
    return [sf.Gaussian_MF(c, width / math.sqrt(2.0)) for c in centres]


def _simpful_system(col, row, table, operators):
    """col/row: (name, labels, membership functions); table[row][col]."""
    fs = sf.FuzzySystem(show_banner=False, operators=operators)
    for name, labels, mfs in (col, row):
        fs.add_linguistic_variable(
            name,
            sf.LinguisticVariable(
                [sf.FuzzySet(function=mf, term=lab) for lab, mf in zip(labels, mfs, strict=True)]
            ),
        )
    for lab, value in OUT.items():
        fs.set_crisp_output_value(lab, value)
    fs.add_rules(
        [
            f"IF ({col[0]} IS {cl}) AND ({row[0]} IS {rl}) THEN (out IS {table[i][j]})"
            for i, rl in enumerate(row[1])
            for j, cl in enumerate(col[1])
        ]
    )

    def evaluate(x, y):
        fs.set_variable(col[0], float(x))
        fs.set_variable(row[0], float(y))
        return float(fs.Sugeno_inference(["out"])["out"])

    return evaluate


def _oracle_cases():
    q2 = ("qa", Q2_LABELS, _tri_sets(Q2_CENTRES))
    dq2 = ("qb", DQ2_LABELS, _tri_sets(DQ2_CENTRES))
    kp_e = ("ea", FIVE, _gauss_sets(np.linspace(-0.02, 0.02, 5), 0.005))
    kp_de = ("eb", FIVE, _gauss_sets(np.linspace(-0.02, 0.02, 5), 0.005))
    kx_e = ("xa", FIVE, _gauss_sets(np.linspace(-0.1, 0.1, 5), 0.025))
    kx_de = ("xb", FIVE, _gauss_sets(np.linspace(-0.1, 0.1, 5), 0.025))
    return {
        "table_i": (table_i_system, q2, dq2, TABLE_I, (PI, 1.0)),
        "table_ii": (table_ii_system, q2, dq2, TABLE_II, (PI, 1.0)),
        "kp": (kp_system, kp_e, kp_de, KP_TABLE, (0.02, 0.02)),
        "kx": (kx_system, kx_e, kx_de, KX_TABLE, (0.1, 0.1)),
    }


@pytest.mark.parametrize("name", ["table_i", "table_ii", "kp", "kx"])
def test_centre_average_equals_simpful_sugeno(name, capsys):
    system, col, row, table, (hx, hy) = _oracle_cases()[name]
    oracle = _simpful_system(col, row, table, ["AND_PRODUCT"])
    rng = np.random.default_rng(SEED + len(name))
    x, y = rng.uniform(-hx, hx, 200), rng.uniform(-hy, hy, 200)
    expected = np.array([oracle(a, b) for a, b in zip(x, y, strict=True)])
    np.testing.assert_allclose(system(x, y), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose([system(a, b) for a, b in zip(x, y, strict=True)], expected,
                               rtol=0, atol=1e-12)


def test_min_inference_equals_simpful_min_and(capsys):
    _, col, row, table, _ = _oracle_cases()["table_i"]
    oracle = _simpful_system(col, row, table, None)  # simpful's default AND is min
    system = table_i_system.with_inference("min")
    rng = np.random.default_rng(SEED)
    x, y = rng.uniform(-PI, PI, 60), rng.uniform(-1, 1, 60)
    expected = np.array([oracle(a, b) for a, b in zip(x, y, strict=True)])
    np.testing.assert_allclose(system(x, y), expected, atol=1e-12)
    np.testing.assert_allclose([system(a, b) for a, b in zip(x, y, strict=True)], expected,
                               atol=1e-12)


# ------------------------------------------------------------------------------------------
# designed k_p and k_x systems
# ------------------------------------------------------------------------------------------


def test_kp_kx_variables_and_symmetry():
    for system, half in ((kp_system, 0.02), (kx_system, 0.1)):
        for v in system.inputs:
            assert v.kind == "gaussian" and v.labels == tuple(FIVE)
            assert v.universe == (-half, half)
            assert v.sigma == pytest.approx(half / 4)  # = half the set spacing
        assert system.output.centres == (1.0, 4.0, 7.0, 10.0)
        for table in (KP_TABLE, KX_TABLE):
            assert [r[::-1] for r in table[::-1]] == table
        rng = np.random.default_rng(SEED)
        e, de = rng.uniform(-half, half, (2, 200))
        np.testing.assert_allclose(system(e, de), system(-e, -de), atol=1e-12)


def test_kp_semantics():
    e = np.linspace(0.0, 0.02, 81)
    grid = np.asarray(kp_system(e[:, None], np.linspace(-0.02, 0.02, 161)[None, :]))
    # minimum at zero error and zero rate (over the e >= 0 half the controller uses)
    assert kp_system(0.0, 0.0) == pytest.approx(grid.min(), abs=1e-12)
    large_growing = kp_system(0.02, 0.02)
    large_shrinking = kp_system(0.02, -0.02)
    assert large_growing == pytest.approx(grid.max(), abs=1e-12)
    assert large_growing > large_shrinking > kp_system(0.0, 0.0)
    assert kp_system(0.01, 0.0) > kp_system(0.0, 0.0)


def test_kx_semantics():
    near_approaching = kx_system(0.0, -0.1)
    assert near_approaching > kx_system(0.0, 0.0) > kx_system(0.1, 0.0)
    assert kx_system(0.05, -0.1) > kx_system(0.05, 0.1)  # approaching beats leaving
    assert kx_system(0.1, 0.1) < 1.2  # far and leaving: (almost) no effect


# ------------------------------------------------------------------------------------------
# output range (property)
# ------------------------------------------------------------------------------------------


@HYPO
@given(x=finite, y=finite)
def test_outputs_within_output_range(x, y):
    for system in (table_i_system, table_ii_system, kp_system, kx_system,
                   RegionTuner("external"), RegionTuner("internal")):
        value = system(x, y)
        assert 1.0 - 1e-12 <= value <= 10.0 + 1e-12
    assert 1.0 - 1e-12 <= table_ii_system.with_inference("min")(x, y) <= 10.0 + 1e-12


def test_outputs_within_range_at_infinities():
    for x, y in itertools.product((-math.inf, math.inf, 0.0), repeat=2):
        for system in (table_i_system, kp_system, RegionTuner("internal")):
            assert 1.0 <= system(x, y) <= 10.0


