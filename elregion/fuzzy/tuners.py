"""Region tuners: Tables I/II's semantics relative to any robot's singular region.

* :class:`RegionTuner`, the β/η coefficient as a function of the normalised distance to a
  singular set and the approach rate, with the region-relative :data:`REGION_TABLES`;
* :class:`RegionInputs` and :func:`exoskeleton_region_inputs`, which map the exoskeleton's elbow
  state to those inputs (with radius π the tuner reproduces Tables I/II exactly).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from elregion.exceptions import InvalidParameter
from elregion.fuzzy._arrays import SCALARS, FloatOrArray, scalar_or_array
from elregion.fuzzy.membership import FuzzyVariable
from elregion.fuzzy.rules import RuleBase
from elregion.fuzzy.tables import _coefficient  # the tables' NA SA MA BA output, so they read alike

__all__ = ["REGION_TABLES", "RegionInputs", "RegionTuner", "exoskeleton_region_inputs"]

_REGION_KINDS = ("external", "internal")

_DISTANCE_LABELS = ("ZO", "PS", "PM", "PB")  # rho = 0, 1/3, 2/3, 1, named as Table I's columns
_APPROACH_LABELS = ("NH", "NL", "ZO", "PL", "PH")  # approach = -1, -0.5, 0, 0.5, 1 (x rate_scale)

REGION_TABLES: Mapping[str, tuple[tuple[str, ...], ...]] = MappingProxyType({
    # rows rho = 0, 1/3, 2/3, 1; columns approach = -1, -0.5, 0, 0.5, 1 (x rate_scale)
    "external": (
        ("BA", "MA", "MA", "MA", "BA"),  # Table I column ZO
        ("NA", "NA", "SA", "MA", "MA"),  # Table I column PS, rows PH..NH (approach = -q̇2)
        ("NA", "NA", "NA", "NA", "SA"),  # Table I column PM, rows PH..NH
        ("NA", "NA", "NA", "NA", "NA"),  # Table I column PB
    ),
    "internal": (
        ("SA", "SA", "MA", "BA", "BA"),  # Table II column PB, rows NH..PH (approach = +q̇2)
        ("NA", "NA", "NA", "SA", "MA"),  # Table II column PM
        ("NA", "NA", "NA", "NA", "NA"),  # Table II column PS
        ("NA", "NA", "NA", "NA", "NA"),  # Table II column ZO
    ),
})
"""Region-relative tables of :class:`RegionTuner`, rows rho, columns approach rate."""


class RegionInputs(NamedTuple):
    """Inputs of a :class:`RegionTuner`.

    Attributes:
        rho: Normalised distance to the singular set d/b [-], ≥ 0 (≥ 1 is outside the region).
        approach: Approach rate −dd/dt [unit of d per second], positive when approaching.
    """

    rho: FloatOrArray
    approach: FloatOrArray


class RegionTuner:
    """Fuzzy coefficient of a singular region's potential, defined relative to the region.

    The paper's Tables I/II place their q2 sets 1.05 rad apart while the region radius is
    0.26 rad, so β hardly varies inside the region. This tuner keeps the tables'
    semantics but reads them as functions of the normalised distance to the set
    ``rho = d / b`` (triangular sets at 0, 1/3, 2/3, 1) and the approach rate
    ``a = -dd/dt`` (triangular sets at −1, −0.5, 0, 0.5, 1 times ``rate_scale``), with product
    inference and centre-average defuzzification. Rows rho, columns a
    (see :data:`REGION_TABLES`)::

        external      a: -1  -.5   0  .5   1      internal      a: -1  -.5   0  .5   1
        rho 0:           BA  MA  MA  MA  BA       rho 0:           SA  SA  MA  BA  BA
        rho 1/3:         NA  NA  SA  MA  MA       rho 1/3:         NA  NA  NA  SA  MA
        rho 2/3:         NA  NA  NA  NA  SA       rho 2/3:         NA  NA  NA  NA  NA
        rho 1:           NA  NA  NA  NA  NA       rho 1:           NA  NA  NA  NA  NA

    Table I is symmetric under ``(q2, q̇2) → (−q2, −q̇2)``, so with the set at q2 = 0, d = |q2|
    and ``a = −sign(q2)·q̇2`` it is a function of (d, a) alone; the external rows are its
    columns ZO, PS, PM, PB. The internal rows are Table II's columns PB, PM, PS, ZO with the set
    at q2 = π and ``a = +q̇2``. With ``b = π`` and ``rate_scale = 1`` the tuner equals the
    paper's tables exactly on the whole (q2, q̇2) universe (:func:`exoskeleton_region_inputs`).

    Outside the region (``rho ≥ 1``) the output is ``out_min``; ``rho < 0`` is read as 0 and
    the approach rate is clamped to ``[-rate_scale, rate_scale]``.

    Monotonicity: the internal tuner is non-decreasing in the approach rate everywhere. The
    external one is not at the set itself: Table I's column ZO is BA at both q̇2 = −1 and +1,
    so for ``rho < 1/3`` a fast *retreat* (a → −rate_scale) raises the coefficient again
    (10 at a = −1 against 7 at a = −0.5 on the set). It is non-decreasing for
    ``a ≥ −rate_scale/2`` and at ``rho ≥ 1/3``; tests/test_fuzzy_tuners.py checks both, and the
    counterexample.

    Args:
        kind: ``"external"`` (Table I semantics) or ``"internal"`` (Table II semantics).
        rate_scale: Approach rate that counts as high [unit of d per second], > 0; 1.0 is the
            paper's q̇2 universe.
        out_min: Output at NA (none affect), the coefficient outside the region.
        out_max: Output at BA (big affect), > ``out_min``; SA and MA are evenly spaced between.

    Raises:
        InvalidParameter: On any invalid argument.
    """

    def __init__(
        self,
        kind: str,
        rate_scale: float = 1.0,
        out_min: float = 1.0,
        out_max: float = 10.0,
    ) -> None:
        if kind not in _REGION_KINDS:
            raise InvalidParameter("kind", kind, f"one of {', '.join(_REGION_KINDS)}")
        rate_scale = float(rate_scale)
        if not (math.isfinite(rate_scale) and rate_scale > 0):
            raise InvalidParameter("rate_scale", rate_scale, "a finite rate > 0")
        out_min, out_max = float(out_min), float(out_max)
        if not (math.isfinite(out_min) and math.isfinite(out_max) and out_min < out_max):
            raise InvalidParameter(
                "(out_min, out_max)", (out_min, out_max), "finite values with out_min < out_max"
            )
        self._kind = kind
        self._rate_scale = rate_scale
        self._out_min = out_min
        self._out_max = out_max
        self._system = RuleBase(
            (
                FuzzyVariable("rho", (0.0, 1.0), _DISTANCE_LABELS),
                FuzzyVariable("approach", (-rate_scale, rate_scale), _APPROACH_LABELS),
            ),
            _coefficient("coefficient", out_min, out_max),
            REGION_TABLES[kind],
            name=f"region_{kind}",
        )

    @property
    def kind(self) -> str:
        """``"external"`` or ``"internal"``."""
        return self._kind

    @property
    def rate_scale(self) -> float:
        """Approach rate that counts as high [unit of d per second]."""
        return self._rate_scale

    @property
    def out_min(self) -> float:
        """Output outside the region (NA)."""
        return self._out_min

    @property
    def out_max(self) -> float:
        """Largest output (BA)."""
        return self._out_max

    @property
    def rule_base(self) -> RuleBase:
        """The underlying 4 x 5 rule base, called as ``rule_base(rho, approach)``."""
        return self._system

    def __call__(self, rho: ArrayLike, approach: ArrayLike) -> FloatOrArray:
        """Coefficient for normalised distance ``rho`` [-] and approach rate [unit of d / s].

        Args:
            rho: d / b, ≥ 0; floats or arrays broadcastable with ``approach``.
            approach: −dd/dt, positive when approaching.

        Returns:
            Coefficient in ``[out_min, out_max]``, float for scalar inputs, else an array.
        """
        if isinstance(rho, SCALARS) and isinstance(approach, SCALARS):
            return self._out_min if rho >= 1.0 else self._system(rho, approach)
        rho_ = np.asarray(rho, dtype=float)
        y = self._system(rho_, approach)
        return scalar_or_array(np.where(rho_ >= 1.0, self._out_min, y))

    def __repr__(self) -> str:
        return (
            f"RegionTuner(kind={self._kind!r}, rate_scale={self._rate_scale:g}, "
            f"out_min={self._out_min:g}, out_max={self._out_max:g}) "
            f"[4 distance x 5 approach-rate triangular sets, product inference]"
        )


def exoskeleton_region_inputs(
    q2: ArrayLike, dq2: ArrayLike, kind: str, radius: float = math.pi / 12
) -> RegionInputs:
    """Map the exoskeleton's elbow state to :class:`RegionTuner` inputs.

    External set q2 = 0: ``d = |q2|`` and ``approach = −sign(q2)·q̇2``. Internal set q2 = ±π:
    ``d = π − |q2|`` and ``approach = sign(q2)·q̇2``. ``q2`` is read on the paper's universe
    [−π, π] without wrapping, with ``sign(0) = +1``; that matches the tables exactly: Table II's
    columns NB (q2 = −π) and PB (q2 = π) differ, so the two ends must stay apart.

    Args:
        q2: Elbow angle [rad], in [−π, π]; any shape broadcastable with ``dq2``.
        dq2: Elbow rate [rad/s].
        kind: ``"external"`` or ``"internal"``.
        radius: Region radius b [rad], > 0; the paper uses π/12, and π reproduces Tables I/II.

    Returns:
        ``RegionInputs(rho, approach)`` with ``rho = d / radius`` [-] and ``approach`` [rad/s].
    """
    if kind not in _REGION_KINDS:
        raise InvalidParameter("kind", kind, f"one of {', '.join(_REGION_KINDS)}")
    if not (math.isfinite(radius) and radius > 0):
        raise InvalidParameter("radius", radius, "a finite radius > 0 [rad]")
    q = np.asarray(q2, dtype=float)
    dq = np.asarray(dq2, dtype=float)
    side = np.where(q >= 0.0, 1.0, -1.0)
    if kind == "external":
        d, approach = np.abs(q), -side * dq
    else:
        d, approach = math.pi - np.abs(q), side * dq
    return RegionInputs(scalar_or_array(d / radius), scalar_or_array(approach))
