r"""Fuzzy systems of the adaptive fuzzy-region-based controller (AFRBC).

Pure numpy, no I/O. Everything a call needs is precomputed at construction, and scalar calls take
a pure-Python path over the firing sets, so that one evaluation inside a 1 kHz control loop costs
a few microseconds.

One concept per module; every name is importable from here:

* :mod:`~elregion.fuzzy.membership`: membership functions :func:`triangular` (paper eq. (13))
  and :func:`gaussian`, and :class:`FuzzyVariable`, a named universe split into labelled sets;
* :mod:`~elregion.fuzzy.rules`: :class:`RuleBase`, an N-input Sugeno system with crisp
  consequents, product (Property 2) or min inference and centre-average defuzzification
  (eq. (14));
* :mod:`~elregion.fuzzy.tables`: the paper's β and η tuners, :data:`table_i_system` and
  :data:`table_ii_system` (Tables I and II, verbatim), and the designed :data:`kp_system` and
  :data:`kx_system`, with the designed tables and their reasoning;
* :mod:`~elregion.fuzzy.tuners`: :class:`RegionTuner`, the same semantics as Tables I/II with the
  distance sets placed inside the singular region, for any robot's singular set;
* :mod:`~elregion.fuzzy.basis`: :class:`FuzzyBasis` (the fuzzy basis ξ(x) of eq. (3)),
  :class:`PerJointBasis` and :class:`JointGaussianBasis`.

Conventions, each stated in full where it applies:

* inputs outside a variable's universe are clamped to it and NaN propagates
  (:mod:`~elregion.fuzzy.membership`), so a rule base's output stays within its consequents
  (:mod:`~elregion.fuzzy.rules`);
* printed tables have one row per label of the second input and one column per label of the
  first, and the systems are called as ``system(first, second)``
  (:meth:`RuleBase.from_table`);
* :func:`gaussian`'s ``sigma`` is the full denominator of ``exp(-((x - centre) / sigma)**2)``,
  so eq. (21)'s σ is ``sigma / 2`` (:mod:`~elregion.fuzzy.membership`).
"""

from __future__ import annotations

from elregion.fuzzy._arrays import FloatOrArray as FloatOrArray
from elregion.fuzzy.basis import FuzzyBasis, JointGaussianBasis, PerJointBasis
from elregion.fuzzy.basis import InputSpec as InputSpec
from elregion.fuzzy.membership import FuzzyVariable, gaussian, triangular
from elregion.fuzzy.rules import RuleBase
from elregion.fuzzy.tables import (
    KP_TABLE,
    KX_TABLE,
    TABLE_I,
    TABLE_II,
    kp_system,
    kx_system,
    table_i_system,
    table_ii_system,
)
from elregion.fuzzy.tuners import (
    REGION_TABLES,
    RegionInputs,
    RegionTuner,
    exoskeleton_region_inputs,
)

# The same names as when this package was one module; the type aliases FloatOrArray and
# InputSpec stay importable from here (re-exported above) without joining the star-import.
__all__ = [
    "KP_TABLE",
    "KX_TABLE",
    "REGION_TABLES",
    "TABLE_I",
    "TABLE_II",
    "FuzzyBasis",
    "FuzzyVariable",
    "JointGaussianBasis",
    "PerJointBasis",
    "RegionInputs",
    "RegionTuner",
    "RuleBase",
    "exoskeleton_region_inputs",
    "gaussian",
    "kp_system",
    "kx_system",
    "table_i_system",
    "table_ii_system",
    "triangular",
]
