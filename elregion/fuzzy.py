r"""Fuzzy systems of the adaptive fuzzy-region-based controller (AFRBC).

Pure numpy, no I/O. Everything a call needs is precomputed at construction, and scalar calls take
a pure-Python path over the firing sets, so that one evaluation inside a 1 kHz control loop costs
a few microseconds.

Contents:

* membership functions :func:`triangular` (paper eq. (13)) and :func:`gaussian`;
* :class:`FuzzyVariable`, a named universe split into labelled sets;
* :class:`RuleBase`, an N-input Sugeno system with crisp consequents, product (Property 2) or min
  inference and centre-average defuzzification (eq. (14));
* the paper's β and η tuners, :data:`table_i_system` and :data:`table_ii_system` (Tables I and II,
  verbatim), and the designed :data:`kp_system` and :data:`kx_system`;
* :class:`RegionTuner`, the same semantics as Tables I/II with the distance sets placed inside the
  singular region, for any robot's singular set;
* :class:`FuzzyBasis` (the fuzzy basis ξ(x) of eq. (3)) and :class:`PerJointBasis`.

Conventions:

* Inputs outside a variable's universe are clamped to it, so the output of a rule base never
  leaves ``[min consequent, max consequent]`` (here ``[1, 10]``) and Gaussian weights never
  underflow to 0/0. NaN propagates.
* Printed tables (the paper's and the designed ones below) have one row per label of the
  *second* input and one column per label of the *first* input; :meth:`RuleBase.from_table` reads
  that layout, and the systems are called as ``system(first, second)``.
* :func:`gaussian` is ``exp(-((x - centre) / sigma)**2)``: ``sigma`` is the full denominator. The
  experiment's printed membership lacks the square (DESIGN erratum 5) and eq. (21) writes
  ``exp(-((x - ι) / (2σ))**2)``; eq. (21)'s σ is our ``sigma / 2``.

Designed k_p and k_x tables (DESIGN §2.7: the paper does not print them). Both use Gaussian sets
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
from bisect import bisect_right
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from operator import mul
from types import MappingProxyType
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elregion.exceptions import InvalidParameter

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

FloatOrArray = float | NDArray[np.float64]

_KINDS = ("triangular", "gaussian")
_INFERENCES = ("product", "min")
_REGION_KINDS = ("external", "internal")
_SCALARS = (float, int)


def _out(y: NDArray[np.float64]) -> FloatOrArray:
    """Return a 0-d result as a Python float and anything else unchanged."""
    return float(y) if y.ndim == 0 else y


def _frozen(a: ArrayLike) -> NDArray[np.float64]:
    """Return a read-only float64 copy of ``a``."""
    arr = np.array(a, dtype=float)
    arr.flags.writeable = False
    return arr


# --------------------------------------------------------------------------------------------
# Membership functions
# --------------------------------------------------------------------------------------------


def triangular(x: ArrayLike, a: ArrayLike, b: ArrayLike, c: ArrayLike) -> FloatOrArray:
    r"""Triangular membership, paper eq. (13).

    .. math:: \mu(x) = \max\left(0, \min\left(\frac{x-a}{b-a}, \frac{c-x}{c-b}\right)\right)

    Args:
        x: Input, any shape.
        a: Left foot (μ = 0), broadcastable with ``x``.
        b: Peak (μ = 1), with ``a < b < c``.
        c: Right foot (μ = 0).

    Returns:
        Membership grade in [0, 1], shape of the broadcast inputs (a float for scalar inputs).

    Raises:
        InvalidParameter: If ``a < b < c`` does not hold.
    """
    a_, b_, c_ = (np.asarray(v, dtype=float) for v in (a, b, c))
    if not (np.all(a_ < b_) and np.all(b_ < c_)):
        raise InvalidParameter("(a, b, c)", (a, b, c), "a < b < c (eq. (13))")
    x_ = np.asarray(x, dtype=float)
    mu = np.maximum(np.minimum((x_ - a_) / (b_ - a_), (c_ - x_) / (c_ - b_)), 0.0)
    return _out(mu)


def gaussian(x: ArrayLike, centre: ArrayLike, sigma: ArrayLike) -> FloatOrArray:
    """Gaussian membership ``exp(-((x - centre) / sigma)**2)``.

    ``sigma`` is the whole denominator: this is the experiment's membership with its missing
    square restored (DESIGN erratum 5). Eq. (21), ``exp(-((x - ι) / (2σ))**2)``, is this function
    with ``sigma = 2σ``.

    Args:
        x: Input, any shape.
        centre: Centre (μ = 1), broadcastable with ``x``.
        sigma: Width, > 0; μ = e⁻¹ at ``|x - centre| = sigma``.

    Returns:
        Membership grade in (0, 1], shape of the broadcast inputs (a float for scalar inputs).

    Raises:
        InvalidParameter: If ``sigma <= 0``.
    """
    s = np.asarray(sigma, dtype=float)
    if not np.all(s > 0):
        raise InvalidParameter("sigma", sigma, "a width > 0")
    z = (np.asarray(x, dtype=float) - np.asarray(centre, dtype=float)) / s
    return _out(np.exp(-(z * z)))


# --------------------------------------------------------------------------------------------
# Fuzzy variables
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FuzzyVariable:
    """A linguistic variable: a universe split into labelled fuzzy sets.

    Triangular sets (eq. (13)) have their feet at the neighbouring centres, so the grades sum to
    1 everywhere and at most two sets fire. The outer sets peak at the outer centres (the
    universe ends by default) and stay at 1 beyond them (shoulders), which only matters when
    custom centres leave a margin inside the universe. Inputs are clamped to the universe.

    Args:
        name: Name of the variable, e.g. ``"q2"``.
        universe: ``(lo, hi)`` with ``lo < hi``, in the variable's unit.
        labels: Names of the sets, at least 2, unique, in increasing order of centre.
        kind: ``"triangular"`` (eq. (13)) or ``"gaussian"`` (:func:`gaussian`).
        centres: Centres of the sets, strictly increasing inside the universe; default evenly
            spaced from ``lo`` to ``hi``.
        sigma: Gaussian width (one value or one per set), > 0; default the mean centre spacing
            ``(hi - lo) / (p - 1)``. Must be ``None`` for triangular sets.

    Raises:
        InvalidParameter: On any invalid argument.
    """

    name: str
    universe: tuple[float, float]
    labels: tuple[str, ...]
    kind: str = "triangular"
    centres: tuple[float, ...] | None = None
    sigma: float | tuple[float, ...] | None = None
    _lo: float = field(init=False, repr=False, compare=False)
    _hi: float = field(init=False, repr=False, compare=False)
    _c: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    # triangular: left feet, rise widths, right feet, fall widths; gaussian: widths
    _a: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _wl: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _r: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _wr: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _s: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _ct: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _st: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        setattr_ = object.__setattr__
        if not isinstance(self.name, str) or not self.name:
            raise InvalidParameter("name", self.name, "a non-empty string")
        try:
            lo, hi = (float(v) for v in self.universe)
        except (TypeError, ValueError):
            raise InvalidParameter("universe", self.universe, "a pair (lo, hi)") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise InvalidParameter("universe", self.universe, "finite (lo, hi) with lo < hi")
        labels = (self.labels,) if isinstance(self.labels, str) else tuple(self.labels)
        if len(labels) < 2 or not all(isinstance(s, str) and s for s in labels):
            raise InvalidParameter("labels", self.labels, "at least 2 non-empty strings")
        if len(set(labels)) != len(labels):
            raise InvalidParameter("labels", self.labels, "unique labels")
        if self.kind not in _KINDS:
            raise InvalidParameter("kind", self.kind, f"one of {', '.join(_KINDS)}")
        p = len(labels)
        if self.centres is None:
            centres = np.linspace(lo, hi, p)
        else:
            centres = np.asarray(self.centres, dtype=float)
            if (
                centres.shape != (p,)
                or not np.all(np.isfinite(centres))
                or np.any(np.diff(centres) <= 0)
                or centres[0] < lo
                or centres[-1] > hi
            ):
                raise InvalidParameter(
                    "centres", self.centres,
                    f"{p} strictly increasing values inside the universe ({lo:g}, {hi:g})",
                )
        setattr_(self, "universe", (lo, hi))
        setattr_(self, "labels", labels)
        setattr_(self, "centres", tuple(float(c) for c in centres))
        setattr_(self, "_lo", lo)
        setattr_(self, "_hi", hi)
        setattr_(self, "_c", _frozen(centres))
        if self.kind == "triangular":
            if self.sigma is not None:
                raise InvalidParameter("sigma", self.sigma, "None for triangular sets")
            gaps = np.diff(centres)
            # Infinite outer feet make the outer sets shoulders. Divisions by the widths (not
            # products with inverses) keep mu exactly 1 at a centre.
            setattr_(self, "_a", _frozen(np.concatenate(([-np.inf], centres[:-1]))))
            setattr_(self, "_wl", _frozen(np.concatenate(([gaps[0]], gaps))))
            setattr_(self, "_r", _frozen(np.concatenate((centres[1:], [np.inf]))))
            setattr_(self, "_wr", _frozen(np.concatenate((gaps, [gaps[-1]]))))
            setattr_(self, "_s", None)
            setattr_(self, "_st", ())
        else:
            sig = None
            raw = (hi - lo) / (p - 1) if self.sigma is None else self.sigma
            try:
                if np.ndim(raw) == 0 or np.shape(raw) == (p,):
                    sig = np.broadcast_to(np.asarray(raw, dtype=float), (p,)).copy()
            except (TypeError, ValueError):
                sig = None
            if sig is None or not np.all(np.isfinite(sig)) or np.any(sig <= 0):
                raise InvalidParameter(
                    "sigma", self.sigma, f"a width > 0, or {p} widths > 0 (one per set)"
                )
            setattr_(self, "sigma", float(sig[0]) if np.all(sig == sig[0]) else tuple(sig))
            for name in ("_a", "_wl", "_r", "_wr"):
                setattr_(self, name, None)
            setattr_(self, "_s", _frozen(sig))
            setattr_(self, "_st", tuple(float(v) for v in sig))
        setattr_(self, "_ct", self.centres)

    @property
    def size(self) -> int:
        """Number of sets p."""
        return len(self.labels)

    @property
    def spacing(self) -> float:
        """Mean distance between neighbouring centres, ``(c_last - c_first) / (p - 1)``."""
        return (self._c[-1] - self._c[0]) / (len(self.labels) - 1)

    def index(self, label: str) -> int:
        """Position of ``label`` among the sets.

        Raises:
            InvalidParameter: If the label is not one of :attr:`labels`.
        """
        try:
            return self.labels.index(label)
        except ValueError:
            raise InvalidParameter(
                f"{self.name} label", label, f"one of {', '.join(self.labels)}"
            ) from None

    def clamp(self, x: ArrayLike) -> FloatOrArray:
        """Clamp ``x`` to the universe ``[lo, hi]`` (NaN stays NaN)."""
        return _out(np.clip(np.asarray(x, dtype=float), self._lo, self._hi))

    def memberships(self, x: ArrayLike) -> NDArray[np.float64]:
        """Membership grades of every set.

        Args:
            x: Input in the variable's unit, any shape; clamped to the universe.

        Returns:
            Grades in [0, 1], shape ``x.shape + (p,)``.
        """
        xc = np.clip(np.asarray(x, dtype=float), self._lo, self._hi)[..., None]
        if self.kind == "triangular":
            rising = (xc - self._a) / self._wl
            falling = (self._r - xc) / self._wr
            return np.clip(np.minimum(rising, falling), 0.0, 1.0)
        z = (xc - self._c) / self._s
        return np.exp(-(z * z))

    def _window(self, x: float) -> tuple[int, tuple[float, ...]]:
        """Scalar memberships as ``(first, grades)``: sets ``first ..`` fire with ``grades``.

        Pure Python: on small arrays each numpy call costs about 1 µs, which would dominate a
        scalar evaluation. Triangular sets give at most two grades, Gaussian sets all p. The
        grades equal :meth:`memberships` to rounding.
        """
        c = self._ct
        if x != x:
            return 0, (math.nan,) * len(c)
        x = min(max(x, self._lo), self._hi)
        if not self._st:
            if x <= c[0]:
                return 0, (1.0,)
            if x >= c[-1]:
                return len(c) - 1, (1.0,)
            k = bisect_right(c, x) - 1
            lo, hi = c[k], c[k + 1]
            w = hi - lo
            return k, ((hi - x) / w, (x - lo) / w)
        return 0, tuple([math.exp(-(((x - ci) / si) ** 2)) for ci, si in zip(c, self._st)])

    def describe(self) -> str:
        """One-line summary: name, number and kind of sets, labels and universe."""
        lo, hi = self.universe
        return (
            f"{self.name}: {self.size} {self.kind} sets {' '.join(self.labels)} "
            f"on ({lo:.6g}, {hi:.6g})"
        )


# --------------------------------------------------------------------------------------------
# Rule bases
# --------------------------------------------------------------------------------------------


class RuleBase:
    r"""N-input Sugeno system with crisp consequents and centre-average defuzzification.

    One rule per combination of input sets (Property 1). The firing strength of rule
    ``r = (l1, ..., ln)`` is ``w_r = Π_i μ_i^{l_i}(x_i)`` (product, Property 2) or
    ``min_i μ_i^{l_i}(x_i)``; the output is eq. (14)

    .. math:: y = \frac{\sum_r w_r\, \bar y_r}{\sum_r w_r}

    where ``ȳ_r`` is the centre of the rule's consequent set in ``output``.

    Args:
        inputs: The input variables ``x1, ..., xn`` (n ≥ 1), in call order.
        output: The output variable; only its labels and centres are used.
        consequents: Consequent labels as a nested sequence indexed
            ``consequents[l1][l2]...[ln]`` in input order (see :meth:`from_table` for the
            printed row/column layout).
        inference: ``"product"`` (default) or ``"min"``.
        name: Name used in the ``repr``.

    Raises:
        InvalidParameter: If the shape of ``consequents`` does not match the inputs, a label is
            unknown, or ``inference`` is not valid.
    """

    def __init__(
        self,
        inputs: Sequence[FuzzyVariable],
        output: FuzzyVariable,
        consequents: Sequence,
        inference: str = "product",
        name: str = "",
    ) -> None:
        inputs = tuple(inputs)
        if not inputs or not all(isinstance(v, FuzzyVariable) for v in inputs):
            raise InvalidParameter("inputs", inputs, "one or more FuzzyVariable")
        if not isinstance(output, FuzzyVariable):
            raise InvalidParameter("output", output, "a FuzzyVariable")
        if inference not in _INFERENCES:
            raise InvalidParameter("inference", inference, f"one of {', '.join(_INFERENCES)}")
        shape = tuple(v.size for v in inputs)
        try:
            labels = np.array(consequents, dtype=object)
        except (TypeError, ValueError):
            labels = np.empty(0, dtype=object)
        if labels.shape != shape:
            raise InvalidParameter(
                "consequents", f"shape {labels.shape}",
                f"shape {shape} (" + " x ".join(f"{v.size} {v.name}" for v in inputs) + ")",
            )
        index = np.empty(shape, dtype=np.intp)
        for pos, label in np.ndenumerate(labels):
            if not isinstance(label, str) or label not in output.labels:
                raise InvalidParameter(
                    f"consequent at {pos}", label, f"one of {', '.join(output.labels)}"
                )
            index[pos] = output.labels.index(label)
        index.flags.writeable = False
        self._inputs = inputs
        self._output = output
        self._inference = inference
        self._name = name
        self._index = index
        self._values = _frozen(np.asarray(output.centres)[index])
        self._flat_values = self._values.ravel()
        self._rows = tuple(tuple(float(v) for v in row) for row in self._values) if (
            len(inputs) == 2
        ) else ()
        self._product = inference == "product"
        self._n = len(inputs)
        self._consequents = labels.tolist()

    @classmethod
    def from_table(
        cls,
        column_input: FuzzyVariable,
        row_input: FuzzyVariable,
        output: FuzzyVariable,
        table: Sequence[Sequence[str]],
        inference: str = "product",
        name: str = "",
    ) -> RuleBase:
        """Build a 2-input system from a table printed as in the paper.

        Args:
            column_input: First input (the table's columns, e.g. ``q2``).
            row_input: Second input (the table's rows, e.g. ``q̇2``).
            output: Output variable.
            table: ``table[row][column]`` consequent labels, one row per ``row_input`` label.
            inference: ``"product"`` or ``"min"``.
            name: Name used in the ``repr``.

        Returns:
            The system, called as ``system(column_value, row_value)``.
        """
        rows = [tuple(r) if not isinstance(r, str) else (r,) for r in table]
        if len(rows) != row_input.size or any(len(r) != column_input.size for r in rows):
            raise InvalidParameter(
                "table", f"{len(rows)} rows of lengths {[len(r) for r in rows]}",
                f"{row_input.size} rows ({row_input.name}: {' '.join(row_input.labels)}) of "
                f"{column_input.size} labels ({column_input.name}: "
                f"{' '.join(column_input.labels)})",
            )
        transposed = [[rows[i][j] for i in range(len(rows))] for j in range(column_input.size)]
        return cls((column_input, row_input), output, transposed, inference, name)

    @property
    def inputs(self) -> tuple[FuzzyVariable, ...]:
        """Input variables in call order."""
        return self._inputs

    @property
    def output(self) -> FuzzyVariable:
        """Output variable."""
        return self._output

    @property
    def inference(self) -> str:
        """``"product"`` or ``"min"``."""
        return self._inference

    @property
    def name(self) -> str:
        """Name of the system."""
        return self._name

    @property
    def rule_count(self) -> int:
        """Number of rules, ``Π p_i``."""
        return int(self._index.size)

    @property
    def consequent_values(self) -> NDArray[np.float64]:
        """Crisp consequent ȳ of every rule, shape ``(p1, ..., pn)``, read-only."""
        return self._values

    def consequent(self, *labels: str) -> str:
        """Consequent label of the rule with antecedent labels ``labels`` (in input order)."""
        if len(labels) != self._n:
            raise InvalidParameter("labels", labels, f"{self._n} labels")
        pos = tuple(v.index(lab) for v, lab in zip(self._inputs, labels, strict=True))
        return self._output.labels[self._index[pos]]

    def with_inference(self, inference: str) -> RuleBase:
        """The same rules with another inference (``"product"`` or ``"min"``)."""
        return RuleBase(self._inputs, self._output, self._consequents, inference, self._name)

    def __call__(self, *xs: ArrayLike) -> FloatOrArray:
        """Evaluate the system.

        Args:
            *xs: One value per input, in the inputs' units; floats or broadcastable arrays.

        Returns:
            Crisp output, a float for scalar inputs, else an array of the broadcast shape.
        """
        if len(xs) != self._n:
            raise InvalidParameter(
                "inputs", f"{len(xs)} values",
                f"{self._n} values ({', '.join(v.name for v in self._inputs)})",
            )
        if self._n == 2 and isinstance(xs[0], _SCALARS) and isinstance(xs[1], _SCALARS):
            return self._scalar2(xs[0], xs[1])
        if all(isinstance(x, _SCALARS) for x in xs):
            mus = [v.memberships(x) for v, x in zip(self._inputs, xs, strict=True)]
            outer = np.multiply.outer if self._product else np.minimum.outer
            w = mus[0]
            for m in mus[1:]:
                w = outer(w, m)
            w = w.ravel()
            return float(w @ self._flat_values) / float(w.sum())
        arrays = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in xs))
        mus = [v.memberships(x) for v, x in zip(self._inputs, arrays, strict=True)]
        k = self._n
        w = mus[0]
        for i, m in enumerate(mus[1:], start=1):
            # w: (..., p1, ..., p_i) -> (..., p1, ..., p_i, p_{i+1})
            a = w[..., None]
            b = m.reshape(m.shape[:-1] + (1,) * i + m.shape[-1:])
            w = a * b if self._product else np.minimum(a, b)
        axes = tuple(range(-k, 0))
        y = (w * self._values).sum(axis=axes) / w.sum(axis=axes)
        return _out(y)

    def _scalar2(self, x1: float, x2: float) -> float:
        """Two scalar inputs, pure Python over the firing sets only (see ``_window``)."""
        if x1 != x1 or x2 != x2:
            return math.nan
        i, w1 = self._inputs[0]._window(x1)
        j, w2 = self._inputs[1]._window(x2)
        rows = self._rows
        end = j + len(w2)
        num = 0.0
        if self._product:
            # Σ_r w_r ȳ_r = μ1ᵀ Ȳ μ2 and Σ_r w_r = (Σ μ1)(Σ μ2).
            for a, wa in enumerate(w1, start=i):
                num += wa * sum(map(mul, w2, rows[a][j:end]))
            return num / (sum(w1) * sum(w2))
        den = 0.0
        for a, wa in enumerate(w1, start=i):
            ws = [wa if wa < wb else wb for wb in w2]
            num += sum(map(mul, ws, rows[a][j:end]))
            den += sum(ws)
        return num / den

    def __repr__(self) -> str:
        ins = "; ".join(v.describe() for v in self._inputs)
        out = self._output
        centres = ", ".join(f"{lab}={c:g}" for lab, c in zip(out.labels, out._ct, strict=True))
        label = f" {self._name!r}" if self._name else ""
        return (
            f"<RuleBase{label}: Sugeno centre-average, {self.rule_count} rules, "
            f"{self._inference} inference; inputs [{ins}]; output {self._output.name} "
            f"({centres})>"
        )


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


# --------------------------------------------------------------------------------------------
# Region tuner
# --------------------------------------------------------------------------------------------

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
    0.26 rad, so β hardly varies inside the region (DESIGN §2). This tuner keeps the tables'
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
    ``a ≥ −rate_scale/2`` and at ``rho ≥ 1/3``; tests/test_fuzzy.py checks both, and the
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
        if isinstance(rho, _SCALARS) and isinstance(approach, _SCALARS):
            return self._out_min if rho >= 1.0 else self._system(rho, approach)
        rho_ = np.asarray(rho, dtype=float)
        y = self._system(rho_, approach)
        return _out(np.where(rho_ >= 1.0, self._out_min, y))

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
    return RegionInputs(_out(d / radius), _out(approach))


# --------------------------------------------------------------------------------------------
# Fuzzy basis functions
# --------------------------------------------------------------------------------------------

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
        self._lo = _frozen([v.universe[0] for v in variables])
        self._hi = _frozen([v.universe[1] for v in variables])
        self._centres = _frozen(np.concatenate([v.centres for v in variables]))
        if self._all_gaussian:
            self._widths = _frozen(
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
    ``p^(2n)`` for one basis over all of (q, q̇) (DESIGN §2.8, §3).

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
