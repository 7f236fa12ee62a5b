"""``region_tuned``: the fixed-coefficient ``region`` controller, tuned on the scenario by its runs.

A comparison with fixed coefficients is fair only when they are tuned as carefully as the
controller they are compared with. ``region_tuned`` is :class:`~elregion.controllers.AFRBC` with
its fuzzy tuners off, exactly as ``region``, whose fixed β = η, k_p and k_x are chosen when the
controller is built (in its factory, which receives the scenario) by running ``region`` on the
scenario once per setting tried: the runs a user would do by hand, with the same duration,
noise seed, start, plant and model error; only the four coefficients change. Every run is
deterministic (the scenario's own seed), so a tuning is reproducible run for run.

The search (section ``region_tuned``, :class:`~elregion.scenario.params.RegionTunedParams`):

1. **The grid**, log-spaced over the fuzzy tuners' output range 1–10 and a little beyond:
   β = η ∈ {0.3, 1, 3, 10} (the push coefficients of the external and internal regions, tied as
   the fuzzy tuner ties them) × k_p ∈ {1, 2, 3, 5, 10}, at the first k_x value.
2. **A pattern search past the grid** (``search: extend``, the default; ``grid`` stops after
   the grid): a compass search over log β and log k_p from the grid's best setting. Each
   coordinate's values are kept as a sorted list, at first the grid's; the neighbours of the
   current best are the adjacent values, and past an end of the list the next value in the
   ratio of the list's last two (10 → 20 for k_p, 0.3 → 0.09 for β), within ``beta_bounds``
   and ``k_p_bounds``. The (up to four) neighbours are run; the best eligible one that lowers
   the RMSE becomes the current best. When none does, the steps are halved (the geometric
   midpoints between the best and its neighbours join the lists), until every neighbouring
   value is within a factor ``resolution`` (1.1) of the best's, or the runs reach ``max_runs``
   (60, the grid's included). A coordinate given one value is held, not searched.
3. **k_x** ∈ {1, 3, 10}, only on a robot with internal task regions (elsewhere k_x acts on
   nothing and keeps the scenario's value): ``k_x_search: line`` (default) runs the other k_x
   values at the best (β, k_p); ``grid`` runs the product with the grid. k_x acts only while
   the tool is inside a transition region a ≤ ‖x − x_r‖ < a_r, so on a path that never goes
   there every k_x gives the same run, bit for bit, and the line search loses nothing.

Which settings are eligible (a diverged, failed, chattering, saturated or untracked run never
is): those whose run has the status ``ok`` by the shared rule
(:func:`elregion.simulation.metrics.run_status`), and, with ``keep_out`` (default), that enter the
singular regions no more often than the grid's eligible-status run with the fewest entries,
and end outside them if any grid run does — region's job is to keep the arm out of its
singular regions, and without this the RMSE alone drives β to its bound: on the exoskeleton
β = 0.001 tracks to 1.6 mm by sitting 5.6 s inside the region, a law that no longer avoids the
singularity it is for.

Rules, over the eligible settings run:

* the best setting by RMSE: the least ``task_rmse_m``;
* the effort-best setting at equal-or-better RMSE: the least
  ``effort_minus_gravity_window_nm2s`` (over the metrics' window, where the RMSE is taken)
  among the settings with RMSE ≤ best RMSE × (1 + ``rmse_tolerance``), 2 % by default;
* ties go to the setting run first, so the choice is deterministic;
* the report says where the search stopped (``on_bound``: ``beta_low``, ``k_p_high``, … for a
  chosen value at a bound of the search — the bounds in ``extend`` mode, the grid's ends in
  ``grid`` mode — where a better setting may lie beyond; ``stopped_by``: why each neighbour
  of the chosen setting was not taken; ``converged``: the steps reached the resolution before
  ``max_runs``; ``interior``: converged and on no bound).

The controller runs the best setting by RMSE (``select: effort``: the effort-best one). It is a
:class:`TunedRegion`, an AFRBC with the chosen coefficients fixed; its ``tuning`` attribute (a
frozen :class:`TuningResult`) and ``repr`` say what was chosen, and :meth:`TunedRegion.report`
gives it as plain data (``elregion compare`` puts it under ``params``).

Where the runs run: in this process by default (one singular-set search per robot and process,
kept in a module-level :class:`~elregion.simulation.build.DiscoveryCache`); with ``workers`` > 1
or a ``scheduler``, on Dask through the sweep engine (:func:`elregion.sweep.engine.run_sweep`, one
sweep over k_p per β and k_x of each batch, on one shared client; each task searches the
singular sets itself, as every sweep run does). Both give the same rows. Inside a Dask worker
(a sweep of ``region_tuned`` itself) the runs always run in-process: no cluster is started
from a worker.

Tuning is cached in memory per process, keyed by the scenario's plain data less what the search
sets or what cannot change a run (the controller name, β, η, k_p, k_x, the fuzzy tuning
switches, the ``region_tuned`` section's selection rule, tolerance and engine options), so
``compare`` and a second build of the same scenario do not tune again. The tuning runs use
``region``: a ``region_tuned`` asked for while its own search is running is refused
(:class:`~elregion.exceptions.InvalidParameter`), never recursed into.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import threading
import time
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING, Any

from elregion.controllers.afrbc import AFRBC
from elregion.controllers.builtin import check_afrbc
from elregion.exceptions import ConfigError, ElregionError, InvalidParameter
from elregion.scenario.params import RegionTunedParams

if TYPE_CHECKING:  # pragma: no cover
    from elregion.scenario.config import Scenario
    from elregion.scenario.registry import ControllerContext

from elregion.tuning.search import _decide, search
from elregion.tuning.settings import (
    _SECTION,
    _SET_BY_GRID,
    Setting,
    SettingResult,
    TuningResult,
    _Grid,
    _grid,
    check_params,
)

__all__ = ["TunedRegion", "cache_clear", "cache_size", "check_params", "region_tuned", "tune"]


# ----------------------------------------------------------------------------- running
_DISCOVERY: Any = None  # the DiscoveryCache of the in-process runs (made on first use)
_CACHE: dict[str, tuple[tuple[SettingResult, ...], dict[str, Any], str, float,
                        dict[str, Any]]] = {}
_LOCK = threading.Lock()
_ACTIVE = threading.local()  # set while this thread runs a tuning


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
    from elregion.simulation.build import DiscoveryCache

    with _LOCK:
        if _DISCOVERY is None:
            _DISCOVERY = DiscoveryCache()
        return _DISCOVERY


def _base_scenario(scenario: Scenario) -> Scenario:
    """The scenario the runs run: the same, with the ``region`` controller."""
    from elregion.scenario.config import apply_overrides

    return apply_overrides(scenario, {"controller": "region"})


def _key(base: Scenario, grid: _Grid) -> str:
    from elregion.scenario.config import scenario_to_dict

    data = scenario_to_dict(base)
    data.pop("controller", None)
    for section, names in _SET_BY_GRID.items():
        for name in names:
            data[section].pop(name, None)
    data.pop(_SECTION, None)  # its grid and search are in the key as values, not as text
    return json.dumps({"scenario": data, "grid": dataclasses.asdict(grid)}, sort_keys=True,
                      allow_nan=False)


def _row_result(setting: Setting, row: dict[str, Any]) -> SettingResult:
    """A setting's result from a sweep row (its ``tracking`` is the rule's status)."""
    def num(key: str) -> float | None:
        v = row.get(key)
        return None if v is None or not math.isfinite(float(v)) else float(v)

    finished = row.get("status") == "ok"
    status = str(row.get("tracking") or "ok") if finished else str(row.get("status"))
    error = str(row.get("tracking_reason") or "") if finished else str(row.get("error") or "")
    entries = row.get("region_entries")
    return SettingResult(setting, num("task_rmse_m"), num("effort_minus_gravity_nm2s"),
                         num("torque_rate_nm_s"), status, error,
                         num("effort_minus_gravity_window_nm2s"),
                         None if entries is None else int(entries),
                         num("time_in_singular_region_s"), num("exit_singular_region_s"))


def _one_line(e: BaseException) -> str:
    text = str(e) if isinstance(e, ElregionError) else f"{type(e).__name__}: {e}"
    return " ".join(text.split())


def _run_in_process(base: Scenario, settings: Sequence[Setting]) -> list[SettingResult]:
    """Build and simulate each setting here, as a sweep task would (failures are rows)."""
    from elregion.scenario.config import apply_overrides
    from elregion.simulation.build import build
    from elregion.simulation.loop import simulate
    from elregion.simulation.metrics import run_status
    from elregion.sweep.engine import _divergence_error  # the sweep rows' wording

    cache = _discovery()
    out = []
    for s in settings:
        row: dict[str, Any]
        try:
            setup = build(apply_overrides(base, s.overrides()), "region_tuned", cache=cache)
            result = simulate(setup)
            row = dict(result.metrics())
            if result.diverged:
                row["status"], row["error"] = "diverged", _divergence_error(result)
            else:
                decided = run_status(row, pose=setup.robot.task.kind == "pose")
                row["status"], row["tracking"] = "ok", decided.status
                row["tracking_reason"] = decided.reason
        except Exception as e:  # a failed run is a row, as in a sweep  # noqa: BLE001
            row = {"status": "failed", "error": _one_line(e)}
        out.append(_row_result(s, row))
    return out


class _Dask:
    """The sweep engine on one client for every batch of settings of a tuning."""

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

    def run(self, base: Scenario, settings: Sequence[Setting]) -> list[SettingResult]:
        """The settings, as one sweep over k_p (× k_x) per β (and k_x), in the given order."""
        groups: dict[float, list[Setting]] = {}
        for s in settings:
            groups.setdefault(s.beta, []).append(s)
        found: dict[tuple[float, float, float], SettingResult] = {}
        for beta, group in groups.items():
            k_p = tuple(dict.fromkeys(s.k_p for s in group))
            k_x = tuple(dict.fromkeys(s.k_x for s in group))
            wanted = {(s.k_p, s.k_x) for s in group}
            if len(wanted) == len(k_p) * len(k_x):  # a product: one sweep
                blocks = [(k_p, k_x)]
            else:  # one sweep per k_x
                blocks = [(tuple(s.k_p for s in group if s.k_x == x), (x,)) for x in k_x]
            for kp, kx in blocks:
                for r in self._sweep(base, beta, kp, kx):
                    found[(r.setting.beta, r.setting.k_p, r.setting.k_x)] = r
        return [found[(s.beta, s.k_p, s.k_x)] for s in settings]

    def _sweep(self, base: Scenario, beta: float, k_p: Sequence[float], k_x: Sequence[float]
               ) -> list[SettingResult]:
        from elregion.scenario.config import apply_overrides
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
              ) -> tuple[list[SettingResult], dict[str, Any]]:
    """Every setting the search runs, in the order run, and where it stopped."""
    dask = _Dask(params) if engine == "dask" else None

    def run(settings: Sequence[Setting]) -> list[SettingResult]:
        if dask is not None:
            return dask.run(base, settings)
        return _run_in_process(base, settings)

    try:
        return search(run, grid)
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
        InvalidParameter: A bad grid, no eligible setting, or called from inside a tuning.
        ConfigError: Dask is asked for and missing, or its scheduler cannot be reached.
    """
    from elregion.scenario.config import validate_scenario

    scenario = validate_scenario(scenario)
    if params is None:
        params = scenario.section(_SECTION)
    with _tuning():
        base = _base_scenario(scenario)
        if has_task_regions is None:
            from elregion.simulation.build import build

            # The task regions the law pulls from (none of a set it passes through): k_x's.
            law = build(base, cache=_discovery()).controller
            has_task_regions = bool(getattr(law, "task_regions", ()))
        grid = _grid(params, has_task_regions, scenario.task_space.k_x)
        key = _key(base, grid)
        cached = _CACHE.get(key) if use_cache else None
        if cached is not None:
            results, grid_dict, used, wall, stop = cached
        else:
            if engine is None:
                engine = "dask" if (params.workers > 1 or params.scheduler) \
                    and not _inside_dask_worker() else "in-process"
            if engine not in ("in-process", "dask"):
                raise InvalidParameter("engine", engine, "in-process or dask")
            start = time.perf_counter()
            found, stop = _evaluate(base, params, grid, engine)
            results = tuple(found)
            wall = time.perf_counter() - start
            grid_dict, used = grid.to_dict(), engine
            if use_cache:
                with _LOCK:
                    _CACHE[key] = (results, grid_dict, used, wall, stop)
    entries, end_outside = stop["eligible"]
    best, frugal, chosen = _decide(results, params.rmse_tolerance, params.select, entries,
                                   end_outside)
    public = {k: v for k, v in stop.items() if k != "eligible"}
    return TuningResult(results, best, frugal, chosen, params.select, params.rmse_tolerance,
                        grid_dict, used, wall, from_cache=cached is not None, stop=public,
                        eligible_entries=entries)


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
                f"{len(self.tuning.results)} settings, RMSE {rmse:.4g} mm"
                + (f", on {', '.join(self.tuning.on_bound)}" if self.tuning.on_bound else "")
                + ")")

def region_tuned(ctx: ControllerContext) -> TunedRegion:
    """``region`` with β = η, k_p, k_x tuned on the scenario by a grid of region runs.

    The tuning (:func:`elregion.tuning.tuned.tune`, cached per process) runs here, at build
    time; the controller is ``region`` at the chosen coefficients, with the result in its
    ``tuning`` attribute.
    """
    sc = ctx.scenario
    afrbc_params = sc.section("afrbc")
    check_afrbc(afrbc_params, ctx.model)  # the section region reads, refused before any run
    tuning = tune(sc, ctx.params, has_task_regions=bool(ctx.task_regions))
    chosen = tuning.chosen.setting
    fixed_regions = dataclasses.replace(sc.regions, tuning="off", beta=chosen.beta,
                                        eta=chosen.eta)
    fixed_task = dataclasses.replace(sc.task_space, tune_kp=False, tune_kx=False,
                                     k_p=chosen.k_p, k_x=chosen.k_x)
    return TunedRegion(ctx.model, ctx.regions, ctx.task_regions, fixed_regions, fixed_task,
                       afrbc_params, q_range=ctx.q_range, torque_limit=ctx.torque_limit,
                       name=ctx.name, tuning=tuning)
