"""Tests of elregion.fuzzy.membership: the membership functions and FuzzyVariable."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from elregion.exceptions import InvalidParameter
from elregion.fuzzy import FuzzyVariable, gaussian, table_i_system, triangular
from tests.test_fuzzy import FIVE, PI, Q2_CENTRES, Q2_LABELS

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


