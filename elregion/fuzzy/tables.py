r"""The β, η, k_p and k_x tuners: the paper's Tables I and II and the designed k_p/k_x tables.

* :data:`table_i_system` and :data:`table_ii_system`, the β and η tuners of Tables I and II,
  verbatim (:data:`TABLE_I`, :data:`TABLE_II`);
* :data:`kp_system` and :data:`kx_system`, built from the designed :data:`KP_TABLE` and
  :data:`KX_TABLE` below.

All four are 2-input :class:`~elregion.fuzzy.rules.RuleBase` systems with product inference.
The printed tables have one row per label of the *second* input and one column per label of the
*first* input, and the systems are called as ``system(first, second)``. Inputs are clamped to
their universes, so each output stays in ``[1, 10]``.

Designed k_p and k_x tables (the paper does not print them). Both use Gaussian sets
NB NS ZO PS PB evenly spaced over the universe with ``sigma`` equal to half the set spacing
(0.005 for k_p, 0.025 for k_x: a neighbouring set weighs e⁻⁴ ≈ 0.02 at a centre, so each
cell's consequent is nearly reached there, while halfway between centres both sets weigh e⁻¹),
and the output sets NA SA MA BA with crisp centres 1, 4, 7, 10.

k_p (task-prioritised region). Inputs: ``e = ‖x − x_d‖`` [m] and ``de = d‖x − x_d‖/dt`` [m/s],
both on (−0.02, 0.02); the controller feeds ``e ≥ 0``, so positive ``de`` means the error grows.
Rows ``de``, columns ``e``::

            e:  NB  NS  ZO  PS  PB
    de NB:      BA  MA  SA  SA  MA
    de NS:      BA  MA  NA  SA  MA
    de ZO:      BA  SA  NA  SA  BA
    de PS:      MA  SA  NA  MA  BA
    de PB:      MA  SA  SA  MA  BA

Reasoning (read the ``e ≥ 0`` half, columns ZO..PB): a large error that keeps growing gets the
biggest pull (BA); a large error that is already shrinking gets a little less (MA) to save effort,
as the paper's Fig. 14 discussion describes; the pull is smallest (NA) at zero error and zero rate
and stays small while the error is small. The negative half is the mirror image: the table is
symmetric under ``(e, de) → (−e, −de)``, so a signed error would be treated alike.

k_x (internal task-space singular region). Inputs: ``e = ‖x − x_r‖`` [m], the distance to the
region's reference point, and its rate ``de`` [m/s], both on (−0.1, 0.1). Rows ``de``, columns
``e``::

            e:  NB  NS  ZO  PS  PB
    de NB:      NA  NA  BA  MA  SA
    de NS:      NA  NA  MA  SA  NA
    de ZO:      NA  SA  MA  SA  NA
    de PS:      NA  SA  MA  NA  NA
    de PB:      SA  MA  BA  NA  NA

Reasoning (``e ≥ 0`` half): near ``x_r`` and approaching it (``de < 0``) the barrier must be
strongest (BA), and it stays noticeable a little farther out while approaching fast (MA, SA);
when far away or leaving (``de > 0``) it has no extra effect (NA). The ZO column is MA at rest and
BA at high speed either way, like Table I's ZO column. Symmetric under ``(e, de) → (−e, −de)``.
"""

from __future__ import annotations

import math

from elregion.fuzzy.membership import FuzzyVariable
from elregion.fuzzy.rules import RuleBase

__all__ = [
    "KP_TABLE",
    "KX_TABLE",
    "TABLE_I",
    "TABLE_II",
    "kp_system",
    "kx_system",
    "table_i_system",
    "table_ii_system",
]


def _coefficient(
    name: str, lo: float = 1.0, hi: float = 10.0, kind: str = "triangular"
) -> FuzzyVariable:
    """Output variable NA SA MA BA, centres evenly spaced on (lo, hi) (1, 4, 7, 10 by default)."""
    return FuzzyVariable(name, (lo, hi), ("NA", "SA", "MA", "BA"), kind)


_Q2 = FuzzyVariable("q2", (-math.pi, math.pi), ("NB", "NM", "NS", "ZO", "PS", "PM", "PB"))
_DQ2 = FuzzyVariable("dq2", (-1.0, 1.0), ("NH", "NL", "ZO", "PL", "PH"))

TABLE_I: tuple[tuple[str, ...], ...] = (
    # q2:  NB    NM    NS    ZO    PS    PM    PB        q̇2
    ("NA", "NA", "NA", "BA", "MA", "SA", "NA"),  # NH
    ("NA", "NA", "NA", "MA", "MA", "NA", "NA"),  # NL
    ("NA", "NA", "SA", "MA", "SA", "NA", "NA"),  # ZO
    ("NA", "NA", "MA", "MA", "NA", "NA", "NA"),  # PL
    ("NA", "SA", "MA", "BA", "NA", "NA", "NA"),  # PH
)
"""Paper Table I (external singularity q2 = 0), rows q̇2 NH..PH, columns q2 NB..PB."""

TABLE_II: tuple[tuple[str, ...], ...] = (
    ("BA", "MA", "NA", "NA", "NA", "NA", "SA"),  # NH
    ("BA", "SA", "NA", "NA", "NA", "NA", "SA"),  # NL
    ("MA", "NA", "NA", "NA", "NA", "NA", "MA"),  # ZO
    ("SA", "NA", "NA", "NA", "NA", "SA", "BA"),  # PL
    ("SA", "NA", "NA", "NA", "NA", "MA", "BA"),  # PH
)
"""Paper Table II (internal singularity q2 = ±π), rows q̇2 NH..PH, columns q2 NB..PB."""

KP_TABLE: tuple[tuple[str, ...], ...] = (
    # e:   NB    NS    ZO    PS    PB        de
    ("BA", "MA", "SA", "SA", "MA"),  # NB
    ("BA", "MA", "NA", "SA", "MA"),  # NS
    ("BA", "SA", "NA", "SA", "BA"),  # ZO
    ("MA", "SA", "NA", "MA", "BA"),  # PS
    ("MA", "SA", "SA", "MA", "BA"),  # PB
)
"""Designed k_p table (module docstring), rows de NB..PB, columns e NB..PB."""

KX_TABLE: tuple[tuple[str, ...], ...] = (
    ("NA", "NA", "BA", "MA", "SA"),  # NB
    ("NA", "NA", "MA", "SA", "NA"),  # NS
    ("NA", "SA", "MA", "SA", "NA"),  # ZO
    ("NA", "SA", "MA", "NA", "NA"),  # PS
    ("SA", "MA", "BA", "NA", "NA"),  # PB
)
"""Designed k_x table (module docstring), rows de NB..PB, columns e NB..PB."""

_FIVE = ("NB", "NS", "ZO", "PS", "PB")

table_i_system = RuleBase.from_table(_Q2, _DQ2, _coefficient("beta"), TABLE_I, name="table_i")
"""β tuner of the external singular region, paper Table I: ``table_i_system(q2, dq2) -> beta``.

q2 [rad] on (−π, π), 7 triangular sets NB..PB centred at −π, −2π/3, ..., π; q̇2 [rad/s] on
(−1, 1), 5 triangular sets NH NL ZO PL PH; β on (1, 10), sets NA SA MA BA at 1, 4, 7, 10.
"""

table_ii_system = RuleBase.from_table(_Q2, _DQ2, _coefficient("eta"), TABLE_II, name="table_ii")
"""η tuner of the internal singular region, paper Table II: ``table_ii_system(q2, dq2) -> eta``.

Same variables as :data:`table_i_system`.
"""

kp_system = RuleBase.from_table(
    FuzzyVariable("e", (-0.02, 0.02), _FIVE, "gaussian", sigma=0.005),
    FuzzyVariable("de", (-0.02, 0.02), _FIVE, "gaussian", sigma=0.005),
    _coefficient("k_p", kind="gaussian"),
    KP_TABLE,
    name="kp",
)
"""k_p tuner of the task-prioritised region (designed table): ``kp_system(e, de) -> k_p``.

e [m] and de [m/s] on (−0.02, 0.02), Gaussian sets NB..PB with sigma = spacing/2 = 0.005.
"""

kx_system = RuleBase.from_table(
    FuzzyVariable("e", (-0.1, 0.1), _FIVE, "gaussian", sigma=0.025),
    FuzzyVariable("de", (-0.1, 0.1), _FIVE, "gaussian", sigma=0.025),
    _coefficient("k_x", kind="gaussian"),
    KX_TABLE,
    name="kx",
)
"""k_x tuner of an internal task-space singular region (designed table): ``kx_system(e, de)``.

e [m] and de [m/s] on (−0.1, 0.1), Gaussian sets NB..PB with sigma = spacing/2 = 0.025.
"""
