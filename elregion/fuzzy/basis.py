r"""Fuzzy basis functions ξ(x) of the adaptive approximator Θ̂ᵀξ (paper eq. (3)).

* :class:`FuzzyBasis`, ξ(x) over any inputs, with a pure-Python scalar call and a vectorised
  :meth:`FuzzyBasis.batch`;
* :class:`PerJointBasis`, one small basis per joint, so the rule count grows linearly with the
  number of joints;
* :class:`JointGaussianBasis`, the per-joint Gaussian bases of the controller evaluated for all
  joints in one vectorised pass.

Inputs are clamped to their universes: far outside one the outer set keeps weight 1 instead of
every Gaussian underflowing to 0/0. ξ ≥ 0 and Σ ξ = 1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elregion.exceptions import InvalidParameter
from elregion.fuzzy._arrays import frozen
from elregion.fuzzy.membership import FuzzyVariable

__all__ = ["FuzzyBasis", "InputSpec", "JointGaussianBasis", "PerJointBasis"]

InputSpec = tuple[float, float, int] | FuzzyVariable


class FuzzyBasis:
    r"""Fuzzy basis ξ(x) of paper eq. (3).

    With μ_i the membership vector of input ``x_i`` (p_i sets) and ``μ̂_i = μ_i / Σ μ_i``,

    .. math:: \xi(x) = \hat\mu_1 \otimes \hat\mu_2 \otimes \dots \otimes \hat\mu_m

    which is eq. (3) because ``Σ_{l1..lm} Π_i μ_i^{l_i} = Π_i Σ_l μ_i^l``. The rule
    ``(l1, ..., lm)`` sits at index ``np.ravel_multi_index((l1, ..., lm), (p1, ..., pm))``
    (first input slowest). ξ ≥ 0 and Σ ξ = 1. Inputs are clamped to their universes.

    Args:
        inputs: Per input either ``(lo, hi, p)`` (p ≥ 2 Gaussian sets evenly spaced from lo to
            hi) or a :class:`FuzzyVariable` (used as it is).
        sigma: Gaussian width per ``(lo, hi, p)`` input (one value for all, or one per input,
            ``None`` entries meaning the default), > 0; default the centre spacing
            ``(hi - lo) / (p - 1)``.

    Raises:
        InvalidParameter: On any invalid argument.
    """

    def __init__(
        self,
        inputs: Sequence[InputSpec],
        sigma: float | Sequence[float | None] | None = None,
    ) -> None:
        inputs = list(inputs)
        if not inputs:
            raise InvalidParameter("inputs", inputs, "one or more (lo, hi, p) or FuzzyVariable")
        m = len(inputs)
        if sigma is None or isinstance(sigma, (int, float)):
            sigmas: list[float | None] = [sigma] * m
        else:
            sigmas = list(sigma)
            if len(sigmas) != m:
                raise InvalidParameter("sigma", sigma, f"one width or {m} widths (one per input)")
        variables = []
        for i, (spec, s) in enumerate(zip(inputs, sigmas, strict=True)):
            if isinstance(spec, FuzzyVariable):
                if sigma is not None and s is not None:
                    raise InvalidParameter(
                        f"sigma[{i}]", s, "None for a FuzzyVariable input (set its own sigma)"
                    )
                variables.append(spec)
                continue
            try:
                lo, hi, p = spec
            except (TypeError, ValueError):
                raise InvalidParameter(
                    f"inputs[{i}]", spec, "(lo, hi, p) or a FuzzyVariable"
                ) from None
            if isinstance(p, bool) or not isinstance(p, (int, np.integer)) or p < 2:
                raise InvalidParameter(f"inputs[{i}] p", p, "an integer number of sets >= 2")
            if s is not None and not (isinstance(s, (int, float)) and s > 0 and math.isfinite(s)):
                raise InvalidParameter(f"sigma[{i}]", s, "a width > 0")
            variables.append(
                FuzzyVariable(
                    f"x{i}", (lo, hi), tuple(f"A{i}_{k}" for k in range(int(p))), "gaussian",
                    sigma=s,
                )
            )
        self._variables = tuple(variables)
        sizes = [v.size for v in variables]
        self._sizes = tuple(sizes)
        self._rule_count = int(np.prod(sizes))
        self._all_gaussian = all(v.kind == "gaussian" for v in variables)
        # Flat layout of every input's sets, so one vectorised pass computes all memberships.
        self._owner = np.repeat(np.arange(m), sizes)
        self._starts = np.concatenate(([0], np.cumsum(sizes)[:-1])).astype(np.intp)
        self._slices = [slice(int(a), int(a) + n) for a, n in zip(self._starts, sizes,
                                                                  strict=True)]
        self._lo = frozen([v.universe[0] for v in variables])
        self._hi = frozen([v.universe[1] for v in variables])
        self._centres = frozen(np.concatenate([v.centres for v in variables]))
        if self._all_gaussian:
            self._widths = frozen(
                np.concatenate([v._s for v in variables])
            )

    @property
    def variables(self) -> tuple[FuzzyVariable, ...]:
        """Per-input fuzzy variables."""
        return self._variables

    @property
    def n_inputs(self) -> int:
        """Number of inputs m."""
        return len(self._variables)

    @property
    def sizes(self) -> tuple[int, ...]:
        """Number of sets per input ``(p1, ..., pm)``."""
        return self._sizes

    @property
    def rule_count(self) -> int:
        """Number of rules ``Π p_i`` = length of ξ."""
        return self._rule_count

    def _normalised(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Per-input normalised memberships, flat layout, shape ``x.shape[:-1] + (Σ p_i,)``."""
        if self._all_gaussian:
            xc = np.clip(x, self._lo, self._hi)[..., self._owner]
            z = (xc - self._centres) / self._widths
            mu = np.exp(-(z * z))
        else:
            mu = np.concatenate(
                [v.memberships(x[..., i]) for i, v in enumerate(self._variables)], axis=-1
            )
        sums = np.add.reduceat(mu, self._starts, axis=-1)
        return mu / sums[..., self._owner]

    def __call__(self, x: ArrayLike) -> NDArray[np.float64]:
        """ξ(x).

        Args:
            x: One value per input, shape ``(m,)``.

        Returns:
            ξ, shape ``(rule_count,)``, ξ ≥ 0, Σ ξ = 1.
        """
        x = np.asarray(x, dtype=float)
        if x.shape != (len(self._variables),):
            raise InvalidParameter(
                "x", f"shape {x.shape}", f"shape ({len(self._variables)},); use batch() for (k, m)"
            )
        xi = np.ones(1)
        for v, xv in zip(self._variables, x.tolist(), strict=True):
            # Scalar memberships in pure Python (see FuzzyVariable._window); the per-input
            # normalisation makes the Kronecker product sum to 1.
            first, grades = v._window(xv)
            total = sum(grades)
            norm = [g / total for g in grades]
            if len(norm) == v.size:
                mu = np.array(norm)
            else:
                mu = np.zeros(v.size)
                mu[first : first + len(norm)] = norm
            xi = mu if xi.size == 1 else np.multiply.outer(xi, mu).ravel()
        return xi

    def batch(self, x: ArrayLike) -> NDArray[np.float64]:
        """ξ for many points.

        Args:
            x: Points, shape ``(k, m)``.

        Returns:
            ξ per point, shape ``(k, rule_count)``.
        """
        x = np.asarray(x, dtype=float)
        if x.ndim != 2 or x.shape[1] != len(self._variables):
            raise InvalidParameter("x", f"shape {x.shape}", f"shape (k, {len(self._variables)})")
        k = x.shape[0]
        mu = self._normalised(x)
        xi = mu[:, self._slices[0]]
        for sl in self._slices[1:]:
            xi = (xi[:, :, None] * mu[:, None, sl]).reshape(k, -1)
        return xi

    def __repr__(self) -> str:
        ins = "; ".join(v.describe() for v in self._variables)
        sizes = " x ".join(map(str, self._sizes))
        return f"<FuzzyBasis: {self._rule_count} rules ({sizes}); {ins}>"


class PerJointBasis:
    """One small :class:`FuzzyBasis` per joint, each over that joint's own inputs.

    The cost and the rule count grow linearly with the number of joints instead of as
    ``p^(2n)`` for one basis over all of (q, q̇).

    Args:
        bases: One basis per joint.
        input_indices: For each joint, the indices into the full input vector ``x`` of the
            basis' inputs (``len(input_indices[j]) == bases[j].n_inputs``).

    Raises:
        InvalidParameter: On any invalid argument.
    """

    def __init__(
        self, bases: Sequence[FuzzyBasis], input_indices: Sequence[Sequence[int]]
    ) -> None:
        bases = tuple(bases)
        if not bases or not all(isinstance(b, FuzzyBasis) for b in bases):
            raise InvalidParameter("bases", bases, "one or more FuzzyBasis")
        if len(input_indices) != len(bases):
            raise InvalidParameter(
                "input_indices", input_indices, f"{len(bases)} index lists (one per basis)"
            )
        idx = []
        for j, (b, ind) in enumerate(zip(bases, input_indices, strict=True)):
            arr = np.asarray(ind)
            if (
                arr.shape != (b.n_inputs,)
                or not np.issubdtype(arr.dtype, np.integer)
                or np.any(arr < 0)
            ):
                raise InvalidParameter(
                    f"input_indices[{j}]", ind, f"{b.n_inputs} non-negative integer indices"
                )
            arr = arr.astype(np.intp)
            arr.flags.writeable = False
            idx.append(arr)
        self._bases = bases
        self._indices = tuple(idx)
        self._n_inputs = int(max(int(a.max()) for a in idx)) + 1

    @classmethod
    def joint_local(
        cls,
        n_joints: int,
        position: tuple[float, float, int],
        velocity: tuple[float, float, int] | None = None,
        sigma: float | Sequence[float | None] | None = None,
    ) -> PerJointBasis:
        """Joint j's basis over ``q_j`` (and ``q̇_j``), for ``x = (q, q̇)``.

        Args:
            n_joints: Number of joints n ≥ 1.
            position: ``(lo, hi, p)`` of every joint angle [rad].
            velocity: ``(lo, hi, p)`` of every joint rate [rad/s], or ``None`` to use q only.
            sigma: Passed to each :class:`FuzzyBasis`.

        Returns:
            The per-joint basis; ``x`` is ``q`` (shape (n,)) or ``(q, q̇)`` (shape (2n,)).
        """
        if isinstance(n_joints, bool) or not isinstance(n_joints, (int, np.integer)) or (
            n_joints < 1
        ):
            raise InvalidParameter("n_joints", n_joints, "an integer >= 1")
        specs = [position] if velocity is None else [position, velocity]
        basis = FuzzyBasis(specs, sigma)
        if velocity is None:
            indices = [[j] for j in range(n_joints)]
        else:
            indices = [[j, n_joints + j] for j in range(n_joints)]
        return cls([basis] * n_joints, indices)

    @property
    def bases(self) -> tuple[FuzzyBasis, ...]:
        """Per-joint bases."""
        return self._bases

    @property
    def input_indices(self) -> tuple[NDArray[np.intp], ...]:
        """Per joint, the indices of its inputs in ``x``."""
        return self._indices

    @property
    def rule_counts(self) -> tuple[int, ...]:
        """Rule count of each joint's basis."""
        return tuple(b.rule_count for b in self._bases)

    @property
    def rule_count(self) -> int:
        """Total rule count Σ_j rule_count_j."""
        return sum(self.rule_counts)

    def __call__(self, x: ArrayLike) -> list[NDArray[np.float64]]:
        """Per-joint ξ_j(x_j).

        Args:
            x: Full input vector, shape ``(≥ max index + 1,)``.

        Returns:
            List of ξ_j, shapes ``(rule_count_j,)``.
        """
        x = np.asarray(x, dtype=float)
        if x.ndim != 1 or x.shape[0] < self._n_inputs:
            raise InvalidParameter("x", f"shape {x.shape}", f"shape ({self._n_inputs},)")
        return [b(x[ind]) for b, ind in zip(self._bases, self._indices, strict=True)]

    def batch(self, x: ArrayLike) -> list[NDArray[np.float64]]:
        """Per-joint ξ_j for many points: ``x`` shape ``(k, m)`` → list of ``(k, rule_count_j)``."""
        x = np.asarray(x, dtype=float)
        if x.ndim != 2 or x.shape[1] < self._n_inputs:
            raise InvalidParameter("x", f"shape {x.shape}", f"shape (k, {self._n_inputs})")
        return [b.batch(x[:, ind]) for b, ind in zip(self._bases, self._indices, strict=True)]

    def __repr__(self) -> str:
        return (
            f"<PerJointBasis: {len(self._bases)} joint bases, rules {list(self.rule_counts)}, "
            f"total {self.rule_count}>"
        )


class JointGaussianBasis:
    """Every joint's own fuzzy basis ξ_j(q_j) or ξ_j(q_j, q̇_j), evaluated in one pass.

    The same bases as one :class:`FuzzyBasis` per joint over ``[(lo_j, hi_j, p)]`` (and
    ``(dlo, dhi, p)`` for q̇_j), vectorised across the joints for the 1 kHz control step: a few
    array operations instead of a Python loop over joints.

    Args:
        q_ranges: Per joint ``(lo, hi)`` of the q sets [rad], shape (n, 2).
        sets: Gaussian sets per input p ≥ 2.
        sigma: Gaussian width [rad] (default: the centre spacing, as :class:`FuzzyBasis`).
        dq_range: ``(lo, hi)`` of the q̇ sets [rad/s], or None for bases on q only.
        dq_sigma: Width of the q̇ sets [rad/s] (default: their spacing).

    Raises:
        InvalidParameter: On invalid ranges, set count or widths.
    """

    def __init__(self, q_ranges: ArrayLike, sets: int,
                 sigma: float | None = None, dq_range: tuple[float, float] | None = None,
                 dq_sigma: float | None = None) -> None:
        r = np.asarray(q_ranges, dtype=float)
        if r.ndim != 2 or r.shape[1] != 2 or not np.all(r[:, 0] < r[:, 1]):
            raise InvalidParameter("q_ranges", r.tolist(), "(n, 2) rows lo < hi [rad]")
        if isinstance(sets, bool) or not isinstance(sets, (int, np.integer)) or sets < 2:
            raise InvalidParameter("sets", sets, "an integer number of sets >= 2")
        frac = np.linspace(0.0, 1.0, sets)
        self._lo, self._hi = r[:, :1].copy(), r[:, 1:].copy()
        self._centres = self._lo + (self._hi - self._lo) * frac  # (n, p)
        spacing = (self._hi - self._lo) / (sets - 1)
        widths = spacing if sigma is None else np.full_like(spacing, float(sigma))
        if np.any(~(widths > 0)):
            raise InvalidParameter("sigma", sigma, "a width > 0")
        self._inv_w = 1.0 / widths
        self._lo1, self._hi1 = self._lo[:, 0], self._hi[:, 0]
        self.n, self.sets = r.shape[0], int(sets)
        self._dq = None
        if dq_range is not None:
            dlo, dhi = (float(v) for v in dq_range)
            if not dlo < dhi:
                raise InvalidParameter("dq_range", dq_range, "lo < hi [rad/s]")
            dspacing = (dhi - dlo) / (sets - 1)
            dw = dspacing if dq_sigma is None else float(dq_sigma)
            if not dw > 0:
                raise InvalidParameter("dq_sigma", dq_sigma, "a width > 0")
            self._dq = (dlo, dhi, dlo + (dhi - dlo) * frac, 1.0 / dw)
        self.rule_count = self.sets * (self.sets if self._dq is not None else 1)

    def __repr__(self) -> str:
        inputs = "q_j, q̇_j" if self._dq is not None else "q_j"
        return (f"JointGaussianBasis({self.n} joints, {self.rule_count} rules each over "
                f"({inputs}), {self.rule_count * self.n} in all)")

    def _memberships(self, x: np.ndarray, lo, hi, centres, inv_w) -> np.ndarray:
        z = (np.minimum(np.maximum(x, lo), hi)[:, None] - centres) * inv_w
        mu = np.exp(-(z * z))
        return mu / mu.sum(axis=1, keepdims=True)

    def __call__(self, q: np.ndarray, dq: np.ndarray | None = None) -> np.ndarray:
        """ξ of every joint, shape (rule_count, n): column j is ξ_j (it sums to 1)."""
        mu = self._memberships(q, self._lo1, self._hi1, self._centres, self._inv_w)
        if self._dq is None:
            return mu.T
        if dq is None:
            raise InvalidParameter("dq", None, "joint velocities: this basis is over (q_j, q̇_j)")
        dlo, dhi, dcentres, dinv = self._dq
        nu = self._memberships(dq, dlo, dhi, dcentres, dinv)
        return (mu[:, :, None] * nu[:, None, :]).reshape(self.n, -1).T
