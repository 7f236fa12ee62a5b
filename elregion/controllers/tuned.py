"""``region_tuned``: the fixed-coefficient ``region`` controller, tuned on the scenario by a grid.

A comparison with fixed coefficients is fair only when they are tuned as carefully as the
controller they are compared with. ``region_tuned`` is :class:`~elregion.controllers.AFRBC` with
its fuzzy tuners off, exactly as ``region``, whose fixed β = η, k_p and k_x are chosen when the
controller is built (in its factory, which receives the scenario) by running ``region`` on the
scenario once per setting of a small grid: the runs a user would do by hand, with the same
duration, noise seed, start, plant and model error; only the four coefficients change.

The grid (section ``region_tuned``, :class:`~elregion.params.RegionTunedParams`), log-spaced
over the fuzzy tuners' output range 1–10 and a little beyond:

* β = η ∈ {0.3, 1, 3, 10} (the push coefficients of the external and internal regions, tied as
  the fuzzy tuner ties them: one output range for both),
* k_p ∈ {1, 2, 3, 5, 10},
* k_x ∈ {1, 3, 10}, only on a robot with internal task regions (elsewhere k_x acts on nothing
  and keeps the scenario's value). ``k_x_search: line`` (default) runs the β × k_p grid at the
  first k_x value, then the other k_x values at the best (β, k_p) by RMSE: 20 + 2 runs instead
  of 60. k_x acts only while the tool is inside a transition region a ≤ ‖x − x_r‖ < a_r, so
  on a path that never goes there every k_x gives the same run, bit for bit, and the line
  search loses nothing; ``k_x_search: grid`` runs the full product.

Rules, over the settings whose run ended ``ok`` (a diverged or failed run is never chosen):

* the best setting by RMSE: the least ``task_rmse_m``;
* the effort-best setting at equal-or-better RMSE: the least ``effort_minus_gravity_nm2s``
  among the settings with RMSE ≤ best RMSE × (1 + ``rmse_tolerance``), 2 % by default;
* ties go to the setting run first (grid order: β outer, then k_p, then k_x; the line's k_x
  values after the β × k_p grid), so the choice is deterministic;
* a chosen coefficient at the end of its list is reported (``on_grid_edge``): the best of the
  range may lie beyond it (on the exoskeleton, RMSE falls with k_p and rises with β across the
  whole default grid).

The controller runs the best setting by RMSE (``select: effort``: the effort-best one). It is a
:class:`TunedRegion`, an AFRBC with the chosen coefficients fixed; its ``tuning`` attribute (a
frozen :class:`TuningResult`) and ``repr`` say what was chosen, and :meth:`TunedRegion.report`
gives it as plain data (``elregion compare`` puts it under ``params``).

Where the runs run: in this process by default (one singular-set search per robot and process,
kept in a module-level :class:`~elregion.assembly.DiscoveryCache`); with ``workers`` > 1 or a
``scheduler``, on Dask through the sweep engine (:func:`elregion.sweep.engine.run_sweep`, one
sweep over k_p (× k_x) per β value on one shared client; each task searches the singular sets
itself, as every sweep run does). Both give the same rows. Inside a Dask worker (a sweep of
``region_tuned`` itself) the grid always runs in-process: no cluster is started from a worker.

Tuning is cached in memory per process, keyed by the scenario's plain data less what the grid
sets or what cannot change a run (the controller name, β, η, k_p, k_x, the fuzzy tuning
switches, the ``region_tuned`` section's selection rule, tolerance and engine options), so
``compare`` and a second build of the same scenario do not tune again. The tuning runs use
``region``: a ``region_tuned`` asked for while its own grid is running is refused
(:class:`~elregion.exceptions.InvalidParameter`), never recursed into.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import re
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from elregion.controllers.afrbc import AFRBC
from elregion.exceptions import ConfigError, ElregionError, InvalidParameter
from elregion.params import RegionTunedParams

if TYPE_CHECKING:  # pragma: no cover
    from elregion.config import Scenario
    from elregion.robot import Robot

__all__ = [
    "MAX_SETTINGS",
    "Setting",
    "SettingResult",
    "TunedRegion",
    "TuningResult",
    "cache_clear",
    "cache_size",
    "check_params",
    "parse_values",
    "tune",
]

MAX_SETTINGS = 500  # runs of one tuning: each is a whole run of the scenario
_SECTION = "region_tuned"
# Keys of the scenario that the grid sets, or that the region controller ignores.
_SET_BY_GRID = {"regions": ("beta", "eta", "tuning"),
                "task_space": ("k_p", "k_x", "tune_kp", "tune_kx")}


# ----------------------------------------------------------------------------- the grid
def parse_values(text: str, name: str) -> tuple[float, ...]:
    """The numbers of a grid list such as ``"0.3:1:3:10"`` (colons, commas or spaces).

    Raises:
        InvalidParameter: Empty, not a number, not finite and > 0, or a value given twice.
    """
    expected = "numbers > 0 separated by colons, e.g. 0.3:1:3:10"
    parts = [p for p in re.split(r"[:,\s]+", str(text).strip()) if p]
    if not parts:
        raise InvalidParameter(f"{_SECTION}.{name}", text, expected)
    values: list[float] = []
    for p in parts:
        try:
            v = float(p)
        except ValueError:
            raise InvalidParameter(f"{_SECTION}.{name}", text, expected) from None
        if not (math.isfinite(v) and v > 0):
            raise InvalidParameter(f"{_SECTION}.{name}", text, expected)
        if v in values:
            raise InvalidParameter(f"{_SECTION}.{name}", text, f"{expected}, each once")
        values.append(v)
    return tuple(values)


@dataclass(frozen=True)
class _Grid:
    beta: tuple[float, ...]
    k_p: tuple[float, ...]
    k_x: tuple[float, ...]  # the values searched ((the scenario's k_x,) if not searched)
    k_x_searched: bool
    k_x_search: str

    @property
    def size(self) -> int:
        """Settings it runs."""
        n_kx = len(self.k_x)
        if not self.k_x_searched or self.k_x_search == "grid":
            return len(self.beta) * len(self.k_p) * n_kx
        return len(self.beta) * len(self.k_p) + n_kx - 1

    def to_dict(self) -> dict[str, Any]:
        return {"beta": list(self.beta), "k_p": list(self.k_p),
                "k_x": list(self.k_x) if self.k_x_searched else None,
                "k_x_search": self.k_x_search if self.k_x_searched else None}


def _grid(params: RegionTunedParams, has_task_regions: bool, k_x_default: float) -> _Grid:
    beta = parse_values(params.beta, "beta")
    k_p = parse_values(params.k_p, "k_p")
    k_x = parse_values(params.k_x, "k_x") if has_task_regions else (float(k_x_default),)
    grid = _Grid(beta, k_p, k_x, has_task_regions, params.k_x_search)
    if grid.size > MAX_SETTINGS:
        raise InvalidParameter(_SECTION, grid.size,
                               f"a grid of at most {MAX_SETTINGS} settings (each is a run of "
                               "the whole scenario)")
    return grid


def check_params(params: RegionTunedParams, robot: Robot) -> None:  # noqa: ARG001
    """The registry's check: the grid lists parse and the grid is not too large.

    Raises:
        InvalidParameter: A list that does not parse, or more than :data:`MAX_SETTINGS` runs.
    """
    _grid(params, True, 1.0)


# ----------------------------------------------------------------------------- results
@dataclass(frozen=True)
class Setting:
    """One setting of the fixed coefficients (β = η)."""

    beta: float
    k_p: float
    k_x: float

    @property
    def eta(self) -> float:
        """η, tied to β."""
        return self.beta

    def overrides(self) -> dict[str, float]:
        """The scenario keys it sets (:func:`elregion.config.apply_overrides`)."""
        return {"regions.beta": self.beta, "regions.eta": self.beta,
                "task_space.k_p": self.k_p, "task_space.k_x": self.k_x}

    def to_dict(self) -> dict[str, float]:
        """β, η, k_p, k_x by name."""
        return {"beta": self.beta, "eta": self.beta, "k_p": self.k_p, "k_x": self.k_x}


@dataclass(frozen=True)
class SettingResult:
    """The ``region`` run of one setting.

    Attributes:
        setting: The coefficients.
        task_rmse_m: ``task_rmse_m`` [m] (None if it failed).
        effort_minus_gravity_nm2s: ``effort_minus_gravity_nm2s`` [N²·m²·s].
        torque_rate_nm_s: ``torque_rate_nm_s`` [N·m/s].
        status: ``ok``, ``diverged`` or ``failed`` (as a sweep row's).
        error: Why it diverged or failed ("" for ok).
    """

    setting: Setting
    task_rmse_m: float | None
    effort_minus_gravity_nm2s: float | None
    torque_rate_nm_s: float | None
    status: str
    error: str = ""

    @property
    def ok(self) -> bool:
        """A run that ended normally with finite metrics (the only ones that can be chosen)."""
        return self.status == "ok" and self.task_rmse_m is not None and \
            self.effort_minus_gravity_nm2s is not None

    def to_dict(self) -> dict[str, Any]:
        """The setting and its metrics as plain data."""
        return {**self.setting.to_dict(), "task_rmse_m": self.task_rmse_m,
                "effort_minus_gravity_nm2s": self.effort_minus_gravity_nm2s,
                "torque_rate_nm_s": self.torque_rate_nm_s, "status": self.status,
                **({"error": self.error} if self.error else {})}


@dataclass(frozen=True)
class TuningResult:
    """What the grid found and what the controller runs.

    Attributes:
        results: Every setting run, in grid order (ties go to the earlier one).
        best_rmse: The ok setting of least RMSE.
        best_effort: The ok setting of least effort beyond gravity among those with RMSE ≤
            best RMSE × (1 + ``rmse_tolerance``).
        chosen: The one the controller runs (``best_rmse``, or ``best_effort`` with
            ``select="effort"``).
        select: ``rmse`` or ``effort``.
        rmse_tolerance: The tolerance of the effort rule [-].
        grid: The grid's values (``k_x`` None where it was not searched).
        engine: ``in-process`` or ``dask``.
        wall_time_s: Wall time of the tuning when it ran [s] (a cached result keeps its own).
        from_cache: Taken from this process's cache (no run was made for it).
    """

    results: tuple[SettingResult, ...]
    best_rmse: SettingResult
    best_effort: SettingResult
    chosen: SettingResult
    select: str
    rmse_tolerance: float
    grid: dict[str, Any]
    engine: str
    wall_time_s: float
    from_cache: bool = False

    @property
    def k_x_inert(self) -> bool | None:
        """Whether every k_x value gave the same run at the chosen β and k_p (None: not searched).

        k_x acts only in the transition regions; a path that never reaches one gives the same
        metrics, bit for bit, whatever k_x.
        """
        if not self.grid.get("k_x"):
            return None
        c = self.chosen.setting
        same = [(r.task_rmse_m, r.effort_minus_gravity_nm2s, r.torque_rate_nm_s, r.status)
                for r in self.results if (r.setting.beta, r.setting.k_p) == (c.beta, c.k_p)]
        return len(same) > 1 and all(x == same[0] for x in same)

    @property
    def on_edge(self) -> tuple[str, ...]:
        """The coefficients of the chosen setting at the end of their grid (``"k_p highest"``).

        A best setting at the edge of the grid may not be the best of the coefficient's
        range: a grid reaching further could find a better one.
        """
        out = []
        for name in ("beta", "k_p", "k_x"):
            values = self.grid.get(name)
            if not values or len(values) < 2 or (name == "k_x" and self.k_x_inert):
                continue
            v = getattr(self.chosen.setting, name)
            if v == min(values):
                out.append(f"{name} lowest")
            elif v == max(values):
                out.append(f"{name} highest")
        return tuple(out)

    def report(self) -> dict[str, Any]:
        """The choice as plain JSON-able data: the chosen β, η, k_p, k_x first."""
        counts = {s: sum(r.status == s for r in self.results) for s in ("diverged", "failed")}
        return {
            **self.chosen.setting.to_dict(),
            "selected_by": self.select,
            "on_grid_edge": list(self.on_edge),
            "k_x_inert": self.k_x_inert,
            "task_rmse_m": self.chosen.task_rmse_m,
            "effort_minus_gravity_nm2s": self.chosen.effort_minus_gravity_nm2s,
            "best_rmse": self.best_rmse.to_dict(),
            "best_effort": self.best_effort.to_dict(),
            "rmse_tolerance": self.rmse_tolerance,
            "grid": self.grid,
            "settings_run": len(self.results),
            **counts,
            "engine": self.engine,
            "tuning_wall_time_s": self.wall_time_s,
            "from_cache": self.from_cache,
            "runs": [r.to_dict() for r in self.results],
        }


def _rmse(r: SettingResult) -> float:
    return math.inf if r.task_rmse_m is None else r.task_rmse_m


def _decide(results: Sequence[SettingResult], tolerance: float, select: str) -> tuple[
        SettingResult, SettingResult, SettingResult]:
    """(best by RMSE, effort-best within the tolerance, the selected one)."""
    ok = [r for r in results if r.ok]
    if not ok:
        first = next((r for r in results if r.error), None)
        why = f"; first: {first.error}" if first is not None else ""
        raise InvalidParameter(_SECTION, f"{len(results)} settings",
                               f"a grid with at least one setting whose region run ends ok "
                               f"(none did{why})")
    # min() keeps the first of equal keys: ties go to the earlier setting.
    best = min(ok, key=_rmse)
    bound = _rmse(best) * (1.0 + tolerance)
    near = [r for r in ok if _rmse(r) <= bound]
    frugal = min(near, key=lambda r: float(r.effort_minus_gravity_nm2s or 0.0))
    return best, frugal, (frugal if select == "effort" else best)


# ----------------------------------------------------------------------------- running
_DISCOVERY: Any = None  # the DiscoveryCache of the in-process runs (made on first use)
_CACHE: dict[str, tuple[tuple[SettingResult, ...], dict[str, Any], str, float]] = {}
_LOCK = threading.Lock()
_ACTIVE = threading.local()  # set while this thread runs a tuning grid


@contextlib.contextmanager
def _tuning() -> Iterator[None]:
    if getattr(_ACTIVE, "on", False):
        raise InvalidParameter("controller", _SECTION, "a controller other than region_tuned "
                               "inside region_tuned's own tuning runs (they use region)")
    _ACTIVE.on = True
    try:
        yield
    finally:
        _ACTIVE.on = False


def cache_size() -> int:
    """Tunings kept in this process's cache."""
    return len(_CACHE)


def cache_clear() -> None:
    """Forget every tuning (and the singular sets of the in-process runs)."""
    global _DISCOVERY
    with _LOCK:
        _CACHE.clear()
        _DISCOVERY = None


def _discovery() -> Any:
    """The singular sets of the in-process runs: one search per robot and process."""
    global _DISCOVERY
    from elregion.assembly import DiscoveryCache

    with _LOCK:
        if _DISCOVERY is None:
            _DISCOVERY = DiscoveryCache()
        return _DISCOVERY


def _base_scenario(scenario: Scenario) -> Scenario:
    """The scenario the grid runs: the same, with the ``region`` controller."""
    from elregion.config import apply_overrides

    return apply_overrides(scenario, {"controller": "region"})


def _key(base: Scenario, grid: _Grid) -> str:
    from elregion.config import scenario_to_dict

    data = scenario_to_dict(base)
    data.pop("controller", None)
    for section, names in _SET_BY_GRID.items():
        for name in names:
            data[section].pop(name, None)
    data.pop(_SECTION, None)  # its grid is in the key as values, not as text
    return json.dumps({"scenario": data, "grid": dataclasses.asdict(grid)}, sort_keys=True,
                      allow_nan=False)


def _row_result(setting: Setting, row: dict[str, Any]) -> SettingResult:
    def num(key: str) -> float | None:
        v = row.get(key)
        return None if v is None or not math.isfinite(float(v)) else float(v)

    return SettingResult(setting, num("task_rmse_m"), num("effort_minus_gravity_nm2s"),
                         num("torque_rate_nm_s"), str(row.get("status")),
                         str(row.get("error") or ""))


def _one_line(e: BaseException) -> str:
    text = str(e) if isinstance(e, ElregionError) else f"{type(e).__name__}: {e}"
    return " ".join(text.split())


def _run_in_process(base: Scenario, settings: Sequence[Setting]) -> list[SettingResult]:
    """Build and simulate each setting here, as a sweep task would (failures are rows)."""
    from elregion.assembly import build
    from elregion.config import apply_overrides
    from elregion.sim import simulate
    from elregion.sweep.engine import _divergence_error  # the sweep rows' wording

    cache = _discovery()
    out = []
    for s in settings:
        row: dict[str, Any]
        try:
            result = simulate(build(apply_overrides(base, s.overrides()), "region_tuned",
                                    cache=cache))
            row = dict(result.metrics())
            row["status"] = "diverged" if result.diverged else "ok"
            row["error"] = _divergence_error(result) if result.diverged else ""
        except Exception as e:  # a failed run is a row, as in a sweep  # noqa: BLE001
            row = {"status": "failed", "error": _one_line(e)}
        out.append(_row_result(s, row))
    return out


class _Dask:
    """The sweep engine on one client for every block of settings of a tuning."""

    def __init__(self, params: RegionTunedParams) -> None:
        from elregion.sweep import cluster

        try:
            cluster.require_dask()
        except ImportError as e:
            raise ConfigError(f"{_SECTION}.workers/scheduler: {e}") from None
        self.handles: dict[str, Any] = {}
        cluster.quiet_resource_tracker()
        if params.scheduler:
            self.client = cluster.connect(self.handles, params.scheduler)
        else:
            self.client = cluster.start_local(self.handles, params.workers)

    def close(self) -> None:
        from elregion.sweep import cluster

        cluster.close(self.handles)

    def run(self, base: Scenario, beta: float, k_p: Sequence[float], k_x: Sequence[float]
            ) -> list[SettingResult]:
        """The settings β × k_p × k_x (k_x fastest) as one sweep of k_p and k_x at β = η."""
        from elregion.config import apply_overrides
        from elregion.sweep.definition import SweepDefinition
        from elregion.sweep.engine import run_sweep
        from elregion.sweep.grid import GridParam

        point = apply_overrides(base, {"regions.beta": beta, "regions.eta": beta})
        grid = (GridParam("task_space.k_p", "task_space.k_p", tuple(k_p)),
                GridParam("task_space.k_x", "task_space.k_x", tuple(k_x)))
        # samples=1 and no sweep seed: every run is the scenario as configured.
        definition = SweepDefinition(point, "region_tuned", grid)
        outcome = run_sweep(definition, client=self.client)
        return [_row_result(Setting(beta, float(row["task_space.k_p"]),
                                    float(row["task_space.k_x"])), row)
                for row in outcome.rows]


def _inside_dask_worker() -> bool:
    try:
        from distributed import get_worker
    except ImportError:
        return False
    try:
        get_worker()
    except ValueError:
        return False
    return True


def _evaluate(base: Scenario, params: RegionTunedParams, grid: _Grid, engine: str
              ) -> list[SettingResult]:
    """Every setting of the grid, in grid order."""
    dask = _Dask(params) if engine == "dask" else None
    k_x_first = grid.k_x if grid.k_x_search == "grid" or not grid.k_x_searched \
        else grid.k_x[:1]

    def block(beta: float, k_p: Sequence[float], k_x: Sequence[float]) -> list[SettingResult]:
        if dask is not None:
            return dask.run(base, beta, k_p, k_x)
        return _run_in_process(base, [Setting(beta, p, x) for p in k_p for x in k_x])

    try:
        results: list[SettingResult] = []
        for beta in grid.beta:
            results += block(beta, grid.k_p, k_x_first)
        rest = grid.k_x[len(k_x_first):]
        if rest and any(r.ok for r in results):
            # The k_x line at the best (β, k_p) by RMSE of the β × k_p grid.
            best = min((r for r in results if r.ok), key=_rmse).setting
            results += block(best.beta, (best.k_p,), rest)
        return results
    finally:
        if dask is not None:
            dask.close()


def tune(scenario: Scenario, params: RegionTunedParams | None = None, *,
         has_task_regions: bool | None = None, engine: str | None = None,
         use_cache: bool = True) -> TuningResult:
    """Tune the fixed coefficients of ``region`` on ``scenario`` (the rules of the module).

    Args:
        scenario: The scenario to tune on (its controller is ignored: the runs use region).
        params: The grid and options (default: the scenario's ``region_tuned`` section).
        has_task_regions: Whether the robot has internal task regions (k_x is searched only
            then); None: found by building the scenario once.
        engine: ``in-process`` or ``dask``; None: Dask with ``workers`` > 1 or a scheduler
            (in-process inside a Dask worker).
        use_cache: Take a result from this process's cache and keep the new one there.

    Raises:
        InvalidParameter: A bad grid, no setting ending ok, or called from inside a tuning.
        ConfigError: Dask is asked for and missing, or its scheduler cannot be reached.
    """
    from elregion.config import validate_scenario

    scenario = validate_scenario(scenario)
    if params is None:
        params = scenario.section(_SECTION)
    with _tuning():
        base = _base_scenario(scenario)
        if has_task_regions is None:
            from elregion.assembly import build

            has_task_regions = bool(build(base, cache=_discovery()).task_regions)
        grid = _grid(params, has_task_regions, scenario.task_space.k_x)
        key = _key(base, grid)
        cached = _CACHE.get(key) if use_cache else None
        if cached is not None:
            results, grid_dict, used, wall = cached
        else:
            if engine is None:
                engine = "dask" if (params.workers > 1 or params.scheduler) \
                    and not _inside_dask_worker() else "in-process"
            if engine not in ("in-process", "dask"):
                raise InvalidParameter("engine", engine, "in-process or dask")
            start = time.perf_counter()
            results = tuple(_evaluate(base, params, grid, engine))
            wall = time.perf_counter() - start
            grid_dict, used = grid.to_dict(), engine
            if use_cache:
                with _LOCK:
                    _CACHE[key] = (results, grid_dict, used, wall)
    best, frugal, chosen = _decide(results, params.rmse_tolerance, params.select)
    return TuningResult(results, best, frugal, chosen, params.select, params.rmse_tolerance,
                        grid_dict, used, wall, from_cache=cached is not None)


# ----------------------------------------------------------------------------- the controller
class TunedRegion(AFRBC):
    """``region`` (AFRBC with fixed β = η, k_p, k_x) at the coefficients a tuning chose.

    Everything but the coefficients is AFRBC's (its channels, state and update law); the
    tuning is in :attr:`tuning`.

    Args:
        *args, **kwargs: Those of :class:`~elregion.controllers.AFRBC`, the chosen
            coefficients already in its region and task-space parameters.
        tuning: What the grid found.
    """

    def __init__(self, *args: Any, tuning: TuningResult, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.tuning = tuning

    def report(self) -> dict[str, Any]:
        """The chosen coefficients and the effort-best setting, as plain data."""
        return self.tuning.report()

    def __repr__(self) -> str:
        c = self.tuning.chosen
        rmse = c.task_rmse_m * 1e3 if c.task_rmse_m is not None else math.nan
        return (f"TunedRegion(robot={self.model.name!r}, beta=eta={c.setting.beta:g}, "
                f"k_p={c.setting.k_p:g}, k_x={c.setting.k_x:g}, best {self.tuning.select} of "
                f"{len(self.tuning.results)} settings, RMSE {rmse:.4g} mm)")
