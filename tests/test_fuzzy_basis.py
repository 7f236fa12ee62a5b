"""Tests of elregion.fuzzy.basis: FuzzyBasis, PerJointBasis and JointGaussianBasis."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from elregion.exceptions import InvalidParameter
from elregion.fuzzy import FuzzyBasis, FuzzyVariable, JointGaussianBasis, PerJointBasis, gaussian
from tests.test_fuzzy import HYPO, PI, SEED, finite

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


def test_basis_reprs():
    assert "36 rules (6 x 6)" in repr(FuzzyBasis([(-1, 1, 6), (-1, 1, 6)]))
    assert "total 54" in repr(PerJointBasis.joint_local(3, (-1, 1, 6), (-2, 2, 3)))


# ------------------------------------------------------------------------------------------
# JointGaussianBasis
# ------------------------------------------------------------------------------------------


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

