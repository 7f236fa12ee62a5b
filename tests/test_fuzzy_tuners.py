"""Tests of elregion.fuzzy.tuners: RegionTuner and exoskeleton_region_inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from elregion.exceptions import InvalidParameter
from elregion.fuzzy import (
    RegionTuner,
    exoskeleton_region_inputs,
    table_i_system,
    table_ii_system,
)
from tests.test_fuzzy import DQ2_CENTRES, HYPO, OUT, PI, Q2_CENTRES, SEED, TABLE_I, TABLE_II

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


def test_region_tuner_repr():
    assert repr(RegionTuner("internal", rate_scale=2.0)).startswith(
        "RegionTuner(kind='internal', rate_scale=2, out_min=1, out_max=10)"
    )
