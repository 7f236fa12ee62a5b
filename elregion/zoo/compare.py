"""AFRBC against one fixed setting, case by case: does the adaptive law earn its place?

On every case both ran, :func:`duels` sets AFRBC (``a``, by default ``afrbc``) against the
fixed-coefficient law at the setting ``region_tuned`` picks on the arm's nominal case
(``b``, ``region_nominal``), both untouched by the case, and asks two questions:

* **as good** — AFRBC's position RMSE is no larger than the baseline's *and* its effort beyond
  gravity over the same window (``effort_minus_gravity_window_nm2s``) no larger;
* **smoother** — AFRBC's torque rate over the window (``torque_rate_nm_s``) is lower.

A run that did not finish (diverged, failed) loses to one that did, whatever its numbers; two
unfinished runs are no win for either. :func:`summarize` gives the shares per family, per
family and scenario, and over all cases (the issue's goal, read strictly: as good in at least
75 % of them, and smoother in at least 75 % too), and :func:`losses` the cases where AFRBC is
not as good, with their numbers.
Pure functions of the rows.
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from elregion.parsing import finite_number

__all__ = ["GOAL_SHARE", "Duel", "duels", "losses", "summarize"]

GOAL_SHARE = 0.75
"""The share of cases in which AFRBC should be as good (issue 26)."""


@dataclass(frozen=True)
class Duel:
    """One case, run by both controllers.

    Attributes:
        robot, family, scenario, set: The case.
        status_a, status_b: Each run's status (the one rule; ``failed``/``diverged``).
        rmse_a, rmse_b: Position RMSE over the window [m].
        effort_a, effort_b: ∫‖τ − G‖²dt over the window [N²·m²·s].
        rate_a, rate_b: Torque rate over the window [N·m/s].
    """

    robot: str
    family: str
    scenario: str
    set: str
    status_a: str
    status_b: str
    rmse_a: float | None
    rmse_b: float | None
    effort_a: float | None
    effort_b: float | None
    rate_a: float | None
    rate_b: float | None

    @property
    def finished_a(self) -> bool:
        """AFRBC's run finished with its three numbers."""
        return self.status_a not in ("failed", "diverged") and None not in (
            self.rmse_a, self.effort_a, self.rate_a)

    @property
    def finished_b(self) -> bool:
        """The baseline's run finished with its three numbers."""
        return self.status_b not in ("failed", "diverged") and None not in (
            self.rmse_b, self.effort_b, self.rate_b)

    def _decide(self, a_wins: bool) -> bool:
        if not self.finished_a:
            return False
        return True if not self.finished_b else a_wins

    @property
    def as_good(self) -> bool:
        """AFRBC's RMSE and window effort are both no larger than the baseline's."""
        return self._decide(self.finished_a and self.finished_b
                            and self.rmse_a <= self.rmse_b  # type: ignore[operator]
                            and self.effort_a <= self.effort_b)  # type: ignore[operator]

    @property
    def smoother(self) -> bool:
        """AFRBC's torque rate is lower than the baseline's."""
        return self._decide(self.finished_a and self.finished_b
                            and self.rate_a < self.rate_b)  # type: ignore[operator]

    def to_json(self) -> dict[str, Any]:
        """Plain data, with the two verdicts."""
        return {**asdict(self), "as_good": self.as_good, "smoother": self.smoother}


def duels(rows: Iterable[Mapping[str, Any]], a: str = "afrbc", b: str = "region_nominal"
          ) -> list[Duel]:
    """Every case both ``a`` and ``b`` have a row for, in the order of ``a``'s rows.

    Args:
        rows: Rows with ``robot``, ``family``, ``scenario``, ``set``, ``controller``,
            ``status`` and the metrics ``task_rmse_m``, ``effort_minus_gravity_window_nm2s``,
            ``torque_rate_nm_s``.
        a: AFRBC's name.
        b: The baseline's name.
    """
    by: dict[str, dict[tuple, Mapping[str, Any]]] = {a: {}, b: {}}
    order = []
    for r in rows:
        if r.get("controller") not in (a, b):
            continue
        key = (r["robot"], r["family"], r["scenario"], r.get("set") or "")
        by[r["controller"]][key] = r
        if r["controller"] == a:
            order.append(key)
    out = []
    for key in order:
        ra, rb = by[a][key], by[b].get(key)
        if rb is None:
            continue
        out.append(Duel(*key, str(ra.get("status")), str(rb.get("status")),
                        finite_number(ra.get("task_rmse_m")), finite_number(rb.get("task_rmse_m")),
                        finite_number(ra.get("effort_minus_gravity_window_nm2s")),
                        finite_number(rb.get("effort_minus_gravity_window_nm2s")),
                        finite_number(ra.get("torque_rate_nm_s")),
                        finite_number(rb.get("torque_rate_nm_s"))))
    return out


def _median_ratio(pairs: Sequence[tuple[float | None, float | None]]) -> float | None:
    ratios = [x / y for x, y in pairs if x is not None and y is not None and y > 0]
    return statistics.median(ratios) if ratios else None


def _stats(group: Sequence[Duel]) -> dict[str, Any]:
    n = len(group)
    good = sum(d.as_good for d in group)
    smooth = sum(d.smoother for d in group)
    both = [d for d in group if d.finished_a and d.finished_b]
    return {
        "cases": n, "as_good": good, "as_good_share": good / n if n else None,
        "smoother": smooth, "smoother_share": smooth / n if n else None,
        "rmse_no_worse": sum(d.rmse_a <= d.rmse_b for d in both),  # type: ignore[operator]
        "effort_no_more": sum(d.effort_a <= d.effort_b for d in both),  # type: ignore[operator]
        "unfinished_a": sum(not d.finished_a for d in group),
        "unfinished_b": sum(not d.finished_b for d in group),
        "ok_a_only": sum(d.status_a == "ok" != d.status_b for d in group),
        "ok_b_only": sum(d.status_b == "ok" != d.status_a for d in group),
        "ok_both": sum(d.status_a == d.status_b == "ok" for d in group),
        "as_good_when_both_ok": sum(d.as_good for d in group
                                    if d.status_a == d.status_b == "ok"),
        "median_rmse_ratio": _median_ratio([(d.rmse_a, d.rmse_b) for d in both]),
        "median_effort_ratio": _median_ratio([(d.effort_a, d.effort_b) for d in both]),
        "median_rate_ratio": _median_ratio([(d.rate_a, d.rate_b) for d in both]),
    }


def summarize(found: Sequence[Duel]) -> dict[str, Any]:
    """The shares over all cases, per family and per family and scenario.

    Returns:
        ``overall`` and ``families`` (family → stats, with ``scenarios``: scenario → stats);
        each stats dict holds ``cases``, ``as_good`` (count), ``as_good_share``,
        ``smoother``, ``smoother_share``, ``rmse_no_worse``, ``effort_no_more``,
        ``unfinished_a``, ``unfinished_b``, the statuses (``ok_a_only``, ``ok_b_only``,
        ``ok_both`` and ``as_good_when_both_ok``: the verdict above reads the numbers only,
        whatever the status; these say which runs the one rule calls ``ok``) and the medians of
        a/b of RMSE, window effort and torque rate over the cases both finished; and
        ``goal_share`` and ``goal_met``.
    """
    families: dict[str, Any] = {}
    for fam in dict.fromkeys(d.family for d in found):
        group = [d for d in found if d.family == fam]
        scen = {s: _stats([d for d in group if d.scenario == s])
                for s in dict.fromkeys(d.scenario for d in group)}
        families[fam] = {**_stats(group), "scenarios": scen}
    overall = _stats(found)
    met = bool(found) and overall["as_good_share"] >= GOAL_SHARE and \
        overall["smoother_share"] >= GOAL_SHARE
    return {"overall": overall, "families": families, "goal_share": GOAL_SHARE,
            "goal_met": met}


def losses(found: Sequence[Duel]) -> list[Duel]:
    """The cases where AFRBC is not as good (RMSE or window effort larger, or unfinished)."""
    return [d for d in found if not d.as_good]
