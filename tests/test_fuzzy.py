"""Tests of elregion.fuzzy (and the surface plot of elregion.viz.fuzzy_surface).

The paper's tables and set parameters are typed here again, independently of the module, and an
independent implementation (simpful's Sugeno inference) is the oracle for the centre average.
"""

from __future__ import annotations

import ast
import dataclasses
import itertools
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest
import simpful as sf
from hypothesis import given, settings
from hypothesis import strategies as st

from elregion import fuzzy
from elregion.exceptions import InvalidOutputPath, InvalidParameter
from elregion.fuzzy import (
    FuzzyBasis,
    FuzzyVariable,
    JointGaussianBasis,
    PerJointBasis,
    RegionTuner,
    RuleBase,
    exoskeleton_region_inputs,
    gaussian,
    kp_system,
    kx_system,
    table_i_system,
    table_ii_system,
    triangular,
)

SEED = 20261213
HYPO = settings(derandomize=True, database=None, deadline=None, max_examples=100)
PI = math.pi

# ---- the paper's Tables I and II and the designed k_p / k_x tables, typed from the brief ----
# rows q̇2 NH NL ZO PL PH, columns q2 NB NM NS ZO PS PM PB
TABLE_I = [
    "NA NA NA BA MA SA NA".split(),
    "NA NA NA MA MA NA NA".split(),
    "NA NA SA MA SA NA NA".split(),
    "NA NA MA MA NA NA NA".split(),
    "NA SA MA BA NA NA NA".split(),
]
TABLE_II = [
    "BA MA NA NA NA NA SA".split(),
    "BA SA NA NA NA NA SA".split(),
    "MA NA NA NA NA NA MA".split(),
    "SA NA NA NA NA SA BA".split(),
    "SA NA NA NA NA MA BA".split(),
]
# rows de NB NS ZO PS PB, columns e NB NS ZO PS PB
KP_TABLE = [
    "BA MA SA SA MA".split(),
    "BA MA NA SA MA".split(),
    "BA SA NA SA BA".split(),
    "MA SA NA MA BA".split(),
    "MA SA SA MA BA".split(),
]
KX_TABLE = [
    "NA NA BA MA SA".split(),
    "NA NA MA SA NA".split(),
    "NA SA MA SA NA".split(),
    "NA SA MA NA NA".split(),
    "SA MA BA NA NA".split(),
]
OUT = {"NA": 1.0, "SA": 4.0, "MA": 7.0, "BA": 10.0}
Q2_LABELS = "NB NM NS ZO PS PM PB".split()
DQ2_LABELS = "NH NL ZO PL PH".split()
FIVE = "NB NS ZO PS PB".split()
Q2_CENTRES = [-PI, -2 * PI / 3, -PI / 3, 0.0, PI / 3, 2 * PI / 3, PI]
DQ2_CENTRES = [-1.0, -0.5, 0.0, 0.5, 1.0]


# ------------------------------------------------------------------------------------------
# membership functions
# ------------------------------------------------------------------------------------------


def test_triangular_eq13_values():
    a, b, c = -1.0, 0.5, 2.0
    assert triangular(a, a, b, c) == 0.0
    assert triangular(b, a, b, c) == 1.0
    assert triangular(c, a, b, c) == 0.0
    assert triangular(-0.25, a, b, c) == pytest.approx(0.75 / 1.5)  # (x - a) / (b - a)
    assert triangular(1.5, a, b, c) == pytest.approx(0.5 / 1.5)  # (c - x) / (c - b)
    assert triangular(-5.0, a, b, c) == 0.0 and triangular(9.0, a, b, c) == 0.0
    x = np.array([[-2.0, -1.0, -0.25], [0.5, 1.5, 3.0]])
    expected = np.array([[0.0, 0.0, 0.5], [1.0, 1 / 3, 0.0]])
    np.testing.assert_allclose(triangular(x, a, b, c), expected, atol=1e-15)
    assert isinstance(triangular(0.0, a, b, c), float)


@pytest.mark.parametrize("abc", [(0.0, 0.0, 1.0), (0.0, 1.0, 1.0), (1.0, 0.5, 2.0)])
def test_triangular_rejects_bad_support(abc):
    with pytest.raises(InvalidParameter, match="a < b < c"):
        triangular(0.3, *abc)


def test_gaussian_width_convention():
    assert gaussian(0.3, 0.3, 0.2) == 1.0
    assert gaussian(0.5, 0.3, 0.2) == pytest.approx(math.exp(-1.0))
    assert gaussian(0.7, 0.3, 0.2) == pytest.approx(math.exp(-4.0))
    # eq. (21) exp(-((x - ι) / (2σ))²) is gaussian(x, ι, 2σ)
    x, iota, sig = np.linspace(-1, 1, 9), 0.1, 0.3
    np.testing.assert_allclose(
        gaussian(x, iota, 2 * sig), np.exp(-(((x - iota) / (2 * sig)) ** 2)), rtol=1e-15
    )
    for bad in (0.0, -1.0):
        with pytest.raises(InvalidParameter, match="sigma"):
            gaussian(0.0, 0.0, bad)


# ------------------------------------------------------------------------------------------
# FuzzyVariable
# ------------------------------------------------------------------------------------------


def test_variable_default_centres_and_partition_of_unity():
    q2 = table_i_system.inputs[0]
    assert q2.labels == tuple(Q2_LABELS)
    np.testing.assert_allclose(q2.centres, Q2_CENTRES, atol=1e-15)
    x = np.linspace(-4.0, 4.0, 801)  # beyond the universe too
    mu = q2.memberships(x)
    assert mu.shape == (801, 7)
    np.testing.assert_allclose(mu.sum(axis=-1), 1.0, atol=1e-14)
    assert np.all((mu >= 0) & (mu <= 1))
    # outer sets peak at the universe ends; outside, inputs are clamped
    np.testing.assert_array_equal(q2.memberships(-PI), np.eye(7)[0])
    np.testing.assert_array_equal(q2.memberships(PI), np.eye(7)[6])
    np.testing.assert_array_equal(q2.memberships(50.0), q2.memberships(PI))
    np.testing.assert_array_equal(q2.memberships(-np.inf), q2.memberships(-PI))
    # halfway between ZO and PS
    np.testing.assert_allclose(q2.memberships(PI / 6), [0, 0, 0, 0.5, 0.5, 0, 0], atol=1e-15)


def test_variable_triangular_sets_are_eq13_with_feet_at_neighbours():
    v = FuzzyVariable("x", (0.0, 3.0), ("A", "B", "C", "D"))
    x = np.linspace(0.0, 3.0, 31)
    np.testing.assert_allclose(v.memberships(x)[:, 1], triangular(x, 0.0, 1.0, 2.0), atol=1e-15)
    np.testing.assert_allclose(v.memberships(x)[:, 2], triangular(x, 1.0, 2.0, 3.0), atol=1e-15)


def test_variable_custom_centres_have_shoulders():
    v = FuzzyVariable("x", (0.0, 10.0), ("L", "M", "H"), centres=(2.0, 5.0, 8.0))
    np.testing.assert_allclose(v.memberships([0.0, 1.0, 9.5]), [[1, 0, 0], [1, 0, 0], [0, 0, 1]])
    np.testing.assert_allclose(v.memberships(3.5), [0.5, 0.5, 0.0])


def test_variable_gaussian_default_sigma_is_spacing():
    v = FuzzyVariable("e", (-0.02, 0.02), tuple(FIVE), "gaussian")
    assert v.sigma == pytest.approx(0.01)
    np.testing.assert_allclose(v.memberships(0.01), gaussian(0.01, np.array(v.centres), 0.01))
    assert v.memberships(np.zeros((2, 3))).shape == (2, 3, 5)
    w = FuzzyVariable("e", (0.0, 1.0), ("a", "b"), "gaussian", sigma=(0.2, 0.4))
    np.testing.assert_allclose(w.memberships(0.5), [math.exp(-6.25), math.exp(-0.25) ** 6.25])


def test_variable_is_frozen_and_hashable():
    v = FuzzyVariable("x", (0, 1), ["a", "b"])
    assert v.labels == ("a", "b") and v.universe == (0.0, 1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        v.name = "y"  # type: ignore[misc]
    assert v == FuzzyVariable("x", (0.0, 1.0), ("a", "b")) and hash(v) == hash(
        FuzzyVariable("x", (0.0, 1.0), ("a", "b"))
    )
    assert "FuzzyVariable(name='x'" in repr(v)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"universe": (1.0, 1.0)}, "lo < hi"),
        ({"universe": (2.0, 1.0)}, "lo < hi"),
        ({"universe": (0.0, math.inf)}, "finite"),
        ({"universe": 3.0}, "pair"),
        ({"labels": ("a",)}, "at least 2"),
        ({"labels": ("a", "a")}, "unique"),
        ({"kind": "trapezoid"}, "triangular, gaussian"),
        ({"centres": (0.0, 0.0)}, "strictly increasing"),
        ({"centres": (0.0, 2.0)}, "inside the universe"),
        ({"centres": (0.0, 0.5, 1.0)}, "2 strictly"),
        ({"sigma": 0.1}, "None for triangular"),
        ({"kind": "gaussian", "sigma": 0.0}, "width > 0"),
        ({"kind": "gaussian", "sigma": (0.1, 0.2, 0.3)}, "one per set"),
        ({"name": ""}, "non-empty"),
    ],
)
def test_variable_validation(kwargs, match):
    args = {"name": "x", "universe": (0.0, 1.0), "labels": ("a", "b"), **kwargs}
    with pytest.raises(InvalidParameter, match=match) as info:
        FuzzyVariable(**args)
    assert isinstance(info.value, ValueError)


def test_variable_index_lists_labels():
    assert table_i_system.inputs[1].index("PL") == 3
    with pytest.raises(InvalidParameter, match="one of NH, NL, ZO, PL, PH"):
        table_i_system.inputs[1].index("PB")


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
# min inference, vectorisation, RuleBase construction
# ------------------------------------------------------------------------------------------


def test_min_inference_by_hand():
    system = table_i_system.with_inference("min")
    assert system.inference == "min" and table_i_system.inference == "product"
    # weights q2: ZO .75 PS .25; q̇2 NH .75 NL .25 -> min weights .75 .25 .25 .25
    expected = (0.75 * 10 + 0.25 * 7 * 3) / 1.5
    assert system(PI / 12, -0.875) == pytest.approx(expected, abs=1e-12)
    assert system(PI / 12, -0.875) != pytest.approx(table_i_system(PI / 12, -0.875))
    for col in range(7):
        for row in range(5):
            assert system(Q2_CENTRES[col], DQ2_CENTRES[row]) == pytest.approx(
                OUT[TABLE_I[row][col]], abs=1e-12
            )


@pytest.mark.parametrize(
    "system",
    [table_i_system, table_ii_system, kp_system, kx_system, table_i_system.with_inference("min"),
     kx_system.with_inference("min")],
    ids=["table_i", "table_ii", "kp", "kx", "table_i_min", "kx_min"],
)
def test_vectorised_equals_scalar(system):
    rng = np.random.default_rng(SEED)
    (lo1, hi1), (lo2, hi2) = (v.universe for v in system.inputs)
    # include points outside the universes
    x = rng.uniform(lo1 - 0.5 * (hi1 - lo1), hi1 + 0.5 * (hi1 - lo1), (6, 1))
    y = rng.uniform(lo2 - 0.5 * (hi2 - lo2), hi2 + 0.5 * (hi2 - lo2), (7,))
    out = system(x, y)
    assert out.shape == (6, 7)
    expected = [[system(float(a), float(b)) for b in y] for a in x[:, 0]]
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12)
    # numpy scalars and 0-d arrays give floats too
    for a, b in ((np.float64(x[0, 0]), np.float64(y[0])), (np.array(x[0, 0]), y[0])):
        value = system(a, b)
        assert isinstance(value, float)
        assert value == pytest.approx(out[0, 0], abs=1e-12)


def test_nan_propagates():
    assert math.isnan(table_i_system(math.nan, 0.0))
    assert math.isnan(kp_system(0.0, math.nan))
    assert math.isnan(table_i_system.with_inference("min")(math.nan, 0.0))
    assert np.isnan(table_i_system(np.array([math.nan, 0.0]), 0.0))[0]


def test_n_input_rule_base_matches_brute_force():
    a = FuzzyVariable("a", (0.0, 1.0), ("L", "H"))
    b = FuzzyVariable("b", (-1.0, 1.0), ("N", "Z", "P"), "gaussian", sigma=0.7)
    c = FuzzyVariable("c", (0.0, 2.0), ("S", "M", "B"))
    out = FuzzyVariable("y", (0.0, 3.0), ("y0", "y1", "y2", "y3"))
    rng = np.random.default_rng(SEED)
    labels = np.array(out.labels)[rng.integers(0, 4, (2, 3, 3))].tolist()
    for inference in ("product", "min"):
        system = RuleBase((a, b, c), out, labels, inference)
        pts = rng.uniform([0, -1, 0], [1, 1, 2], (20, 3))
        for p in pts:
            mus = [v.memberships(x) for v, x in zip((a, b, c), p, strict=True)]
            num = den = 0.0
            for i, j, k in itertools.product(range(2), range(3), range(3)):
                grades = (mus[0][i], mus[1][j], mus[2][k])
                w = math.prod(grades) if inference == "product" else min(grades)
                num += w * out.centres[out.labels.index(labels[i][j][k])]
                den += w
            assert system(*p) == pytest.approx(num / den, abs=1e-12)
        np.testing.assert_allclose(system(*pts.T), [system(*p) for p in pts], atol=1e-12)
    one = RuleBase((a,), out, ["y0", "y3"])
    assert one(0.25) == pytest.approx(0.75 * 0 + 0.25 * 3)


def test_from_table_layout_rows_are_second_input():
    x = FuzzyVariable("x", (0.0, 1.0), ("x0", "x1"))
    y = FuzzyVariable("y", (0.0, 1.0), ("y0", "y1", "y2"))
    out = FuzzyVariable("o", (1.0, 10.0), tuple(OUT))
    system = RuleBase.from_table(x, y, out, [["NA", "SA"], ["MA", "BA"], ["NA", "BA"]])
    assert system(0.0, 0.5) == pytest.approx(7.0) and system(1.0, 0.5) == pytest.approx(10.0)
    assert system(1.0, 0.0) == pytest.approx(4.0) and system.consequent("x1", "y2") == "BA"


def _vars():
    x = FuzzyVariable("x", (0.0, 1.0), ("x0", "x1"))
    y = FuzzyVariable("y", (0.0, 1.0), ("y0", "y1", "y2"))
    out = FuzzyVariable("o", (1.0, 10.0), tuple(OUT))
    return x, y, out


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ([["NA", "SA"], ["MA", "BA"]], "3 rows"),
        ([["NA", "SA"], ["MA", "BA"], ["NA"]], "3 rows"),
        ([["NA", "SA"], ["MA", "XX"], ["NA", "BA"]], "one of NA, SA, MA, BA"),
    ],
)
def test_rule_base_validation(table, match):
    x, y, out = _vars()
    with pytest.raises(InvalidParameter, match=match):
        RuleBase.from_table(x, y, out, table)


def test_rule_base_validation_other():
    x, y, out = _vars()
    with pytest.raises(InvalidParameter, match="shape"):
        RuleBase((x, y), out, [["NA", "SA"], ["MA", "BA"]])
    with pytest.raises(InvalidParameter, match="product, min"):
        RuleBase((x, y), out, [["NA"] * 3] * 2, inference="max")
    with pytest.raises(InvalidParameter, match="FuzzyVariable"):
        RuleBase((), out, [])
    with pytest.raises(InvalidParameter, match="FuzzyVariable"):
        RuleBase((x, y), {"NA": 1.0}, [["NA"] * 3] * 2)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameter, match=r"2 values \(q2, dq2\)"):
        table_i_system(0.1)


def test_reprs():
    text = repr(table_i_system)
    for part in ("RuleBase", "'table_i'", "Sugeno centre-average", "35 rules", "product",
                 "q2: 7 triangular sets NB NM NS ZO PS PM PB", "dq2: 5 triangular",
                 "NA=1, SA=4, MA=7, BA=10"):
        assert part in text
    assert "gaussian" in repr(kp_system) and "'kp'" in repr(kp_system)
    assert "min inference" in repr(kx_system.with_inference("min"))
    assert repr(RegionTuner("internal", rate_scale=2.0)).startswith(
        "RegionTuner(kind='internal', rate_scale=2, out_min=1, out_max=10)"
    )
    assert "36 rules (6 x 6)" in repr(FuzzyBasis([(-1, 1, 6), (-1, 1, 6)]))
    assert "total 54" in repr(PerJointBasis.joint_local(3, (-1, 1, 6), (-2, 2, 3)))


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
# RegionTuner
# ------------------------------------------------------------------------------------------

# The tuner's tables, typed from the brief: rows rho 0, 1/3, 2/3, 1; columns approach -1..1.
REGION_EXTERNAL = [["BA", "MA", "MA", "MA", "BA"], ["NA", "NA", "SA", "MA", "MA"],
                   ["NA", "NA", "NA", "NA", "SA"], ["NA"] * 5]
REGION_INTERNAL = [["SA", "SA", "MA", "BA", "BA"], ["NA", "NA", "NA", "SA", "MA"],
                   ["NA"] * 5, ["NA"] * 5]
RHO = [0.0, 1 / 3, 2 / 3, 1.0]
APPROACH = [-1.0, -0.5, 0.0, 0.5, 1.0]


@pytest.mark.parametrize(("kind", "table"), [("external", REGION_EXTERNAL),
                                             ("internal", REGION_INTERNAL)])
def test_region_tuner_at_centres(kind, table):
    tuner = RegionTuner(kind)
    for i, rho in enumerate(RHO):
        for j, a in enumerate(APPROACH):
            assert tuner(rho, a) == pytest.approx(OUT[table[i][j]], abs=1e-12)


def test_region_external_rows_are_table_i_columns():
    # rho = 0 is column ZO; rho = 1/3, 2/3, 1 are columns PS, PM, PB read with approach = -q̇2
    cols = {0: 3, 1: 4, 2: 5, 3: 6}
    for i, col in cols.items():
        assert REGION_EXTERNAL[i] == [TABLE_I[4 - j][col] for j in range(5)]
    # ... and, by the point symmetry, columns NS, NM, NB read with approach = +q̇2
    for i, col in {1: 2, 2: 1, 3: 0}.items():
        assert REGION_EXTERNAL[i] == [TABLE_I[j][col] for j in range(5)]
    # internal: columns PB, PM, PS, ZO with approach = +q̇2
    for i, col in {0: 6, 1: 5, 2: 4, 3: 3}.items():
        assert REGION_INTERNAL[i] == [TABLE_II[j][col] for j in range(5)]


@pytest.mark.parametrize(("kind", "system"), [("external", table_i_system),
                                              ("internal", table_ii_system)])
def test_region_tuner_with_radius_pi_equals_paper_tables(kind, system):
    tuner = RegionTuner(kind)
    # at the 35 centres: columns ZO..PB for q2 >= 0 and NB..NS mirrored
    q, dq = np.meshgrid(Q2_CENTRES, DQ2_CENTRES)
    rho, approach = exoskeleton_region_inputs(q, dq, kind, radius=PI)
    np.testing.assert_allclose(tuner(rho, approach), system(q, dq), atol=1e-12)
    for a, b in zip(q.ravel(), dq.ravel(), strict=True):
        inputs = exoskeleton_region_inputs(a, b, kind, radius=PI)
        assert tuner(*inputs) == pytest.approx(system(a, b), abs=1e-12)
    # and everywhere in between (incl. beyond the q̇2 universe, where both clamp)
    rng = np.random.default_rng(SEED)
    q, dq = rng.uniform(-PI, PI, 500), rng.uniform(-1.5, 1.5, 500)
    np.testing.assert_allclose(tuner(*exoskeleton_region_inputs(q, dq, kind, PI)),
                               system(q, dq), atol=1e-12)


def test_exoskeleton_region_inputs():
    r = exoskeleton_region_inputs(PI / 24, -0.3, "external")  # paper radius π/12
    assert r.rho == pytest.approx(0.5) and r.approach == pytest.approx(0.3)
    r = exoskeleton_region_inputs(-PI / 24, -0.3, "external")
    assert r.rho == pytest.approx(0.5) and r.approach == pytest.approx(-0.3)
    r = exoskeleton_region_inputs(PI - PI / 12, 0.2, "internal")
    assert r.rho == pytest.approx(1.0) and r.approach == pytest.approx(0.2)
    r = exoskeleton_region_inputs(-PI, 0.2, "internal")
    assert r.rho == pytest.approx(0.0) and r.approach == pytest.approx(-0.2)
    with pytest.raises(InvalidParameter, match="external, internal"):
        exoskeleton_region_inputs(0.0, 0.0, "both")
    with pytest.raises(InvalidParameter, match="radius"):
        exoskeleton_region_inputs(0.0, 0.0, "external", radius=0.0)


def test_region_tuner_outside_region_is_out_min():
    for kind in ("external", "internal"):
        tuner = RegionTuner(kind, out_min=2.0, out_max=5.0)
        rho = np.array([1.0, 1.0 + 1e-9, 3.0, 1e9])
        np.testing.assert_array_equal(tuner(rho, 0.7), 2.0)
        assert tuner(1.0, 1.0) == 2.0 and tuner(5.0, -3.0) == 2.0
        assert tuner(-0.5, 0.2) == pytest.approx(tuner(0.0, 0.2))  # rho < 0 read as 0


def test_region_tuner_scaling():
    base = RegionTuner("external")
    fast = RegionTuner("external", rate_scale=4.0)
    scaled = RegionTuner("external", out_min=0.0, out_max=1.0)
    rng = np.random.default_rng(SEED)
    rho, a = rng.uniform(0, 1.2, 100), rng.uniform(-1.2, 1.2, 100)
    np.testing.assert_allclose(fast(rho, 4.0 * a), base(rho, a), atol=1e-12)
    np.testing.assert_allclose(scaled(rho, a), (base(rho, a) - 1.0) / 9.0, atol=1e-12)
    assert fast.rate_scale == 4.0 and scaled.out_min == 0.0 and scaled.out_max == 1.0
    assert base.kind == "external" and base.rule_base.rule_count == 20


def test_region_tuner_external_is_not_monotone_at_the_set():
    # Table I's column ZO is BA at both q̇2 = ±1, so right at the set a fast retreat gets BA too:
    # the coefficient falls from approach -1 to -0.5 for rho < 1/3 (documented deviation from
    # "non-decreasing in approach rate near the set").
    tuner = RegionTuner("external")
    assert tuner(0.0, -1.0) == pytest.approx(10.0) and tuner(0.0, -0.5) == pytest.approx(7.0)
    assert tuner(0.2, -0.9) > tuner(0.2, -0.6)


@HYPO
@given(
    rho=st.floats(0.0, 1.0 / 3.0),
    a1=st.floats(-5.0, 5.0),
    a2=st.floats(-5.0, 5.0),
    scale=st.floats(0.1, 10.0),
)
def test_region_tuner_non_decreasing_in_approach_near_the_set(rho, a1, a2, scale):
    lo, hi = sorted((a1, a2))
    internal = RegionTuner("internal", rate_scale=scale)
    assert internal(rho, lo * scale) <= internal(rho, hi * scale) + 1e-12
    # external: from approach -0.5·rate_scale on (see the test above), and everywhere at 1/3
    external = RegionTuner("external", rate_scale=scale)
    lo_e, hi_e = max(lo, -0.5), max(hi, -0.5)
    assert external(rho, lo_e * scale) <= external(rho, hi_e * scale) + 1e-12
    assert external(1 / 3, lo * scale) <= external(1 / 3, hi * scale) + 1e-12


@HYPO
@given(rho=st.floats(0.0, 1.0), a1=st.floats(-2.0, 2.0), a2=st.floats(-2.0, 2.0))
def test_region_tuner_internal_non_decreasing_everywhere(rho, a1, a2):
    lo, hi = sorted((a1, a2))
    tuner = RegionTuner("internal")
    assert tuner(rho, lo) <= tuner(rho, hi) + 1e-12


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kind": "boundary"}, "external, internal"),
        ({"kind": "external", "rate_scale": 0.0}, "rate_scale"),
        ({"kind": "external", "rate_scale": math.nan}, "rate_scale"),
        ({"kind": "external", "out_min": 5.0, "out_max": 5.0}, "out_min < out_max"),
    ],
)
def test_region_tuner_validation(kwargs, match):
    with pytest.raises(InvalidParameter, match=match):
        RegionTuner(**kwargs)


# ------------------------------------------------------------------------------------------
# output range (property)
# ------------------------------------------------------------------------------------------

finite = st.floats(allow_nan=False, allow_infinity=False)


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


# ------------------------------------------------------------------------------------------
# FuzzyBasis and PerJointBasis
# ------------------------------------------------------------------------------------------


def test_fuzzy_basis_is_eq3():
    basis = FuzzyBasis([(-1.0, 1.0, 6), (-2.0, 2.0, 4)], sigma=[None, 0.5])
    assert basis.rule_count == 24 and basis.sizes == (6, 4) and basis.n_inputs == 2
    c1, c2 = np.linspace(-1, 1, 6), np.linspace(-2, 2, 4)
    assert basis.variables[0].sigma == pytest.approx(0.4)  # default = centre spacing
    x = np.array([0.3, -0.7])
    mu1, mu2 = np.asarray(gaussian(x[0], c1, 0.4)), np.asarray(gaussian(x[1], c2, 0.5))
    # eq. (3) by enumerating the rules (l1, l2), first input slowest
    prods = np.array([mu1[i] * mu2[j] for i in range(6) for j in range(4)])
    xi = basis(x)
    np.testing.assert_allclose(xi, prods / prods.sum(), rtol=1e-13)
    assert xi[np.ravel_multi_index((2, 3), (6, 4))] == pytest.approx(
        mu1[2] * mu2[3] / prods.sum()
    )
    assert xi.shape == (24,) and xi.sum() == pytest.approx(1.0, abs=1e-14)


def test_fuzzy_basis_36_rules_batch_and_clamping():
    basis = FuzzyBasis([(-1.0, 1.0, 6), (-1.0, 1.0, 6)])
    assert basis.rule_count == 36
    rng = np.random.default_rng(SEED)
    pts = rng.uniform(-1.5, 1.5, (50, 2))
    batch = basis.batch(pts)
    assert batch.shape == (50, 36)
    np.testing.assert_allclose(batch, np.stack([basis(p) for p in pts]), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(basis([5.0, -9.0]), basis([1.0, -1.0]))


def test_fuzzy_basis_from_variables():
    tri = FuzzyVariable("q", (0.0, 1.0), ("a", "b", "c"))
    gau = FuzzyVariable("w", (-1.0, 1.0), ("n", "z", "p"), "gaussian", sigma=0.5)
    basis = FuzzyBasis([tri, gau])
    x = np.array([0.25, 0.1])
    mu_g = gau.memberships(0.1) / gau.memberships(0.1).sum()
    np.testing.assert_allclose(basis(x), np.kron([0.5, 0.5, 0.0], mu_g), atol=1e-15)
    np.testing.assert_allclose(basis.batch(x[None, :])[0], basis(x), atol=1e-15)
    with pytest.raises(InvalidParameter, match="set its own sigma"):
        FuzzyBasis([tri, (0.0, 1.0, 3)], sigma=0.2)


@HYPO
@given(
    sizes=st.lists(st.integers(2, 6), min_size=1, max_size=3),
    data=st.data(),
)
def test_fuzzy_basis_partition_of_unity(sizes, data):
    basis = FuzzyBasis([(-1.0, 2.0, p) for p in sizes])
    x = data.draw(st.lists(finite, min_size=len(sizes), max_size=len(sizes)))
    xi = basis(x)
    assert xi.shape == (math.prod(sizes),)
    assert np.all(xi >= 0.0)
    assert xi.sum() == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        (([],), {}, "one or more"),
        (([(0.0, 1.0, 1)],), {}, "number of sets >= 2"),
        (([(0.0, 1.0, 2.5)],), {}, "number of sets >= 2"),
        (([(1.0, 0.0, 3)],), {}, "lo < hi"),
        (([(0.0, 1.0)],), {}, r"\(lo, hi, p\)"),
        (([(0.0, 1.0, 3)],), {"sigma": -1.0}, "width > 0"),
        (([(0.0, 1.0, 3)],), {"sigma": [0.1, 0.2]}, "one per input"),
    ],
)
def test_fuzzy_basis_validation(args, kwargs, match):
    with pytest.raises(InvalidParameter, match=match):
        FuzzyBasis(*args, **kwargs)


def test_fuzzy_basis_call_shape_checks():
    basis = FuzzyBasis([(-1.0, 1.0, 3), (-1.0, 1.0, 3)])
    with pytest.raises(InvalidParameter, match=r"shape \(2,\)"):
        basis([0.0, 0.0, 0.0])
    with pytest.raises(InvalidParameter, match=r"shape \(k, 2\)"):
        basis.batch(np.zeros(2))


def test_per_joint_basis():
    n = 4
    pj = PerJointBasis.joint_local(n, (-PI, PI, 6), (-2.0, 2.0, 3))
    assert pj.rule_counts == (18,) * n and pj.rule_count == 18 * n  # linear in n, not 18**n
    rng = np.random.default_rng(SEED)
    q, dq = rng.uniform(-PI, PI, n), rng.uniform(-2, 2, n)
    x = np.concatenate([q, dq])
    xis = pj(x)
    ref = FuzzyBasis([(-PI, PI, 6), (-2.0, 2.0, 3)])
    assert len(xis) == n
    for j, xi in enumerate(xis):
        np.testing.assert_allclose(xi, ref([q[j], dq[j]]), atol=1e-15)
    batch = pj.batch(np.stack([x, -x]))
    assert [b.shape for b in batch] == [(2, 18)] * n
    np.testing.assert_allclose(batch[2][0], xis[2], atol=1e-15)
    q_only = PerJointBasis.joint_local(3, (-PI, PI, 6))
    assert q_only.rule_count == 18 and [len(v) for v in q_only(np.zeros(3))] == [6, 6, 6]
    custom = PerJointBasis([ref, FuzzyBasis([(0.0, 1.0, 2)])], [[0, 2], [1]])
    assert [len(v) for v in custom([0.1, 0.5, -0.2])] == [18, 2]
    assert [tuple(i) for i in custom.input_indices] == [(0, 2), (1,)]


def test_per_joint_basis_validation():
    ref = FuzzyBasis([(0.0, 1.0, 2)])
    with pytest.raises(InvalidParameter, match="FuzzyBasis"):
        PerJointBasis([], [])
    with pytest.raises(InvalidParameter, match="one per basis"):
        PerJointBasis([ref], [[0], [1]])
    with pytest.raises(InvalidParameter, match="1 non-negative integer"):
        PerJointBasis([ref], [[0, 1]])
    with pytest.raises(InvalidParameter, match="1 non-negative integer"):
        PerJointBasis([ref], [[-1]])
    with pytest.raises(InvalidParameter, match="n_joints"):
        PerJointBasis.joint_local(0, (0.0, 1.0, 2))
    with pytest.raises(InvalidParameter, match=r"shape \(3,\)"):
        PerJointBasis([ref], [[2]])([0.0, 0.0])


# ------------------------------------------------------------------------------------------
# module hygiene and the surface plot
# ------------------------------------------------------------------------------------------


def test_fuzzy_module_imports_only_numpy_and_stdlib():
    tree = ast.parse(Path(fuzzy.__file__).read_text())
    modules: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            modules.add(node.module.split(".")[0])
    assert modules <= {"__future__", "math", "bisect", "collections", "dataclasses", "operator",
                       "types", "typing", "numpy", "elregion"}


def test_plot_fuzzy_surface_writes_png(tmp_path):
    from elregion.viz.fuzzy_surface import plot_fuzzy_surface

    out = tmp_path / "table_i.png"
    plot_fuzzy_surface("table_i", out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table_i.png"]  # no temp file left


def test_plot_fuzzy_surface_errors(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    from elregion.viz.fuzzy_surface import plot_fuzzy_surface

    with pytest.raises(InvalidParameter, match="table_i, table_ii, kp, kx"):
        plot_fuzzy_surface("table_iii", tmp_path / "x.png")
    with pytest.raises(InvalidOutputPath, match="missing"):
        plot_fuzzy_surface("kp", tmp_path / "nope" / "kp.png")

    def broken_savefig(self, fh, **kwargs):
        fh.write(b"\x89PNG half a file")
        raise RuntimeError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken_savefig)
    with pytest.raises(RuntimeError, match="disk full"):
        plot_fuzzy_surface("kx", tmp_path / "kx.png")
    assert list(tmp_path.iterdir()) == []  # a failed plot leaves no file, not even a temp one

    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    with pytest.raises(ImportError, match=r"pip install 'matplotlib"):
        plot_fuzzy_surface("kx", tmp_path / "kx.png")
    assert not os.listdir(tmp_path)


@pytest.mark.parametrize("with_dq", [False, True])
def test_joint_gaussian_basis_equals_one_fuzzy_basis_per_joint(with_dq):
    # The controller's vectorised per-joint basis is FuzzyBasis over (q_j[, q̇_j]) for each j.
    ranges = np.array([[-1.0, 1.0], [0.0, 2.5], [-3.0, 0.5]])
    dq_range = (-1.5, 1.5) if with_dq else None
    basis = JointGaussianBasis(ranges, 5, dq_range=dq_range)
    rng = np.random.default_rng(SEED)
    for _ in range(20):
        q = rng.uniform(-3.5, 3.0, 3)  # also outside the ranges (clamped, as FuzzyBasis)
        dq = rng.uniform(-2.0, 2.0, 3)
        xi = basis(q, dq if with_dq else None)
        assert xi.shape == (basis.rule_count, 3)
        np.testing.assert_allclose(xi.sum(axis=0), 1.0, atol=1e-12)
        for j in range(3):
            specs = [(ranges[j, 0], ranges[j, 1], 5)] + ([(*dq_range, 5)] if with_dq else [])
            x = np.array([q[j], dq[j]]) if with_dq else np.array([q[j]])
            np.testing.assert_allclose(xi[:, j], FuzzyBasis(specs)(x), atol=1e-12)
    assert basis.rule_count == (25 if with_dq else 5)
