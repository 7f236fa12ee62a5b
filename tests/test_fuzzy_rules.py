"""Tests of elregion.fuzzy.rules: RuleBase inference, vectorisation and construction.

The paper's systems serve as examples; their tables are tested in tests/test_fuzzy_tables.py.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from elregion.exceptions import InvalidParameter
from elregion.fuzzy import (
    FuzzyVariable,
    RuleBase,
    kp_system,
    kx_system,
    table_i_system,
    table_ii_system,
)
from tests.test_fuzzy import DQ2_CENTRES, OUT, PI, Q2_CENTRES, SEED, TABLE_I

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
