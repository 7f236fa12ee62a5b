"""region_tuned: the fixed-coefficient baseline tuned on the scenario by its region runs.

Tiny grids and 1 s runs of the exoskeleton (16 discovery starts, which find both of its sets);
the pattern search past the grid on synthetic runs (fast), and on the reference case (slow).
"""

from __future__ import annotations

import dataclasses
import json

import pytest

from elregion.controllers import builtin
from elregion.exceptions import ElregionError, InvalidParameter
from elregion.scenario.config import apply_overrides, load_scenario
from elregion.scenario.params import RegionTunedParams
from elregion.simulation.build import DiscoveryCache, build
from elregion.simulation.loop import simulate
from elregion.simulation.metrics import run_status
from elregion.tuning import tuned
from elregion.tuning.tuned import Setting, SettingResult, TunedRegion, _decide, tune
from tests.test_cli import run

# The tuning's line search over k_x needs a task region to pull from: the exoskeleton's q2 = π
# keeps its own only where the arm may not pass through that inner boundary.
GRID = {"region_tuned.beta": "1:10", "region_tuned.k_p": "3:10", "region_tuned.k_x": "1:10",
        "region_tuned.search": "grid", "regions.pass_through": "interior"}


def scenario(**overrides):
    sc, _ = load_scenario(None)
    return apply_overrides(sc, {"duration": 1.0, "singularities.samples": 16,
                                "controller": "region_tuned", **GRID, **overrides})


@pytest.fixture(scope="module")
def tuning():
    """The tuning of ``scenario()`` (kept in the process's cache for the tests that build it)."""
    tuned.cache_clear()
    yield tune(scenario())
    tuned.cache_clear()


@pytest.fixture(scope="module")
def by_hand(tuning):
    """Each setting the tuning ran, run by hand as a user would: region, coefficients set."""
    cache = DiscoveryCache()
    out = {}
    for r in tuning.results:
        sc = apply_overrides(scenario(), {"controller": "region", **r.setting.overrides()})
        out[_key(r)] = simulate(build(sc, cache=cache)).metrics()
    return out


def _key(r: SettingResult) -> tuple[float, float, float]:
    return (r.setting.beta, r.setting.k_p, r.setting.k_x)


def _eligible(t, r: SettingResult) -> bool:
    """keep_out: ok, no more region entries than the grid's fewest, out of them at the end."""
    return r.ok and r.region_entries <= t.eligible_entries and \
        r.exit_singular_region_s is not None


@pytest.mark.slow
def test_the_choice_is_the_argmin_of_rmse_over_the_runs_made_by_hand(tuning, by_hand) -> None:
    t = tuning
    # The line search: the 2 x 2 beta x k_p grid at k_x = 1, then k_x = 10 at the best.
    assert [_key(r) for r in t.results][:4] == [(1, 3, 1), (1, 10, 1), (10, 3, 1), (10, 10, 1)]
    first = min((r for r in t.results[:4] if _eligible(t, r)), key=lambda r: r.task_rmse_m).setting
    assert [_key(r) for r in t.results[4:]] == [(first.beta, first.k_p, 10.0)]
    assert all(r.setting.eta == r.setting.beta for r in t.results)
    for r in t.results:  # every grid run is exactly the run a user would make
        m = by_hand[_key(r)]
        assert r.status == run_status(m, pose=False).status == "ok"
        assert (r.task_rmse_m, r.effort_minus_gravity_nm2s, r.torque_rate_nm_s,
                r.effort_minus_gravity_window_nm2s, r.region_entries) == (
            m["task_rmse_m"], m["effort_minus_gravity_nm2s"], m["torque_rate_nm_s"],
            m["effort_minus_gravity_window_nm2s"], m["region_entries"])
    best = min((r for r in t.results if _eligible(t, r)), key=lambda r: r.task_rmse_m)
    assert t.best_rmse == best and t.chosen == best and t.select == "rmse"
    assert best.task_rmse_m == min(m["task_rmse_m"] for m in by_hand.values()
                                   if m["region_entries"] <= t.eligible_entries)


@pytest.mark.slow
def test_the_effort_best_setting_within_the_tolerance(tuning, by_hand) -> None:
    t = tuning
    eligible = {k: m for k, m in by_hand.items() if m["region_entries"] <= t.eligible_entries}
    bound = min(m["task_rmse_m"] for m in eligible.values()) * 1.02
    near = {k: m for k, m in eligible.items() if m["task_rmse_m"] <= bound}
    assert _key(t.best_effort) == min(
        near, key=lambda k: near[k]["effort_minus_gravity_window_nm2s"])
    assert t.best_effort.task_rmse_m <= bound and t.rmse_tolerance == 0.02
    # From the cache, with other tolerances: all of the grid, or the best RMSE alone.
    wide = tune(scenario(**{"region_tuned.rmse_tolerance": 1.0}))
    assert wide.from_cache and wide.results == t.results
    assert wide.best_effort.effort_minus_gravity_window_nm2s == min(
        m["effort_minus_gravity_window_nm2s"] for m in eligible.values()
        if m["task_rmse_m"] <= 2 * t.best_rmse.task_rmse_m)
    tight = tune(scenario(**{"region_tuned.rmse_tolerance": 0.0}))
    assert tight.best_effort.task_rmse_m == t.best_rmse.task_rmse_m


def test_decide_rules_on_synthetic_rows() -> None:
    def row(b, rmse, effort, status="ok"):
        return SettingResult(Setting(b, 1.0, 1.0), rmse, 10 * (effort or 0), 0.0, status,
                             effort_minus_gravity_window_nm2s=effort)

    rows = [row(1, 0.0040, 50.0), row(2, 0.0030, 90.0), row(3, 0.00305, 60.0),
            row(4, 0.0031, 10.0), row(5, 0.0010, 1.0, "diverged"), row(6, 0.0030, 90.0)]
    best, frugal, chosen = _decide(rows, 0.02, "rmse")
    assert best is rows[1]  # the diverged row is never chosen; a tie goes to the first
    assert frugal is rows[2]  # 0.00305 <= 0.0030 * 1.02 < 0.0031
    assert chosen is best
    assert _decide(rows, 0.05, "effort")[2] is rows[3]
    with pytest.raises(InvalidParameter, match="none did"):
        _decide([row(1, None, None, "failed")], 0.02, "rmse")
    # Neither a chattering nor a saturated run is ever chosen, however close it tracks.
    flagged = [row(1, 0.0040, 50.0), row(2, 0.0010, 1.0, "chattering"),
               row(3, 0.0011, 1.0, "saturated")]
    assert _decide(flagged, 0.02, "rmse")[0] is flagged[0]
    # keep_out: a run that enters the regions more often than allowed is not eligible.
    def entering(r, entries, last_exit):
        return dataclasses.replace(r, region_entries=entries, exit_singular_region_s=last_exit)

    entered = [entering(row(1, 0.0020, 5.0), 3, 9.0), entering(row(2, 0.0030, 5.0), 0, 0.1),
               entering(row(3, 0.0010, 5.0), 0, None)]  # the last ends inside
    assert _decide(entered, 0.02, "rmse", 0, True)[0] is entered[1]
    assert _decide(entered, 0.02, "rmse")[0] is entered[2]


@pytest.mark.slow
def test_tuning_is_deterministic(tuning) -> None:
    again = tune(scenario(), use_cache=False)
    assert again.results == tuning.results and again.chosen == tuning.chosen
    assert again.best_effort == tuning.best_effort
    assert not again.from_cache and not tuning.from_cache


@pytest.mark.slow
def test_a_second_build_does_not_tune_again(monkeypatch) -> None:
    calls = []
    kept = tuned.cache_size()
    real = tuned._run_in_process

    def counting(base, settings):
        calls.append(len(settings))
        return real(base, settings)

    monkeypatch.setattr(tuned, "_run_in_process", counting)
    small = {"region_tuned.beta": "1"}  # 2 k_p at k_x = 1, then k_x = 10: 3 runs
    cache = DiscoveryCache()
    first = build(scenario(**small), cache=cache).controller
    assert sum(calls) == 3 and tuned.cache_size() == kept + 1 and not first.tuning.from_cache
    # Another build, and one differing only in what cannot change a run, reuse it.
    second = build(scenario(**{
        "region_tuned.select": "effort", "region_tuned.rmse_tolerance": 0.05,
        "region_tuned.beta": "1.0", "regions.beta": 3.0, "task_space.k_p": 7.0}),
        cache=cache).controller
    assert sum(calls) == 3 and second.tuning.from_cache
    assert second.tuning.results == first.tuning.results
    assert second.tuning.chosen == second.tuning.best_effort
    # The scenario changed: tuned again.
    build(scenario(**small, seed=3), cache=cache)
    assert sum(calls) == 6 and tuned.cache_size() == kept + 2


@pytest.mark.slow
def test_the_controller_is_region_at_the_chosen_coefficients(tuning) -> None:
    setup = build(scenario())
    ctrl = setup.controller
    c = ctrl.tuning.chosen.setting
    assert isinstance(ctrl, TunedRegion) and ctrl.name == "region_tuned"
    assert (ctrl.rp.tuning, ctrl.rp.beta, ctrl.rp.eta) == ("off", c.beta, c.beta)
    assert (ctrl.tp.tune_kp, ctrl.tp.tune_kx, ctrl.tp.k_p, ctrl.tp.k_x) == (
        False, False, c.k_p, c.k_x)
    assert ctrl.tuning.results == tuning.results and ctrl.tuning.from_cache
    assert f"beta=eta={c.beta:g}" in repr(ctrl) and "of 5 settings" in repr(ctrl)
    # The exoskeleton's tool never nears the shoulder (its internal task region): k_x changes
    # nothing, and is not reported at an edge.
    assert ctrl.tuning.k_x_inert is True
    edges = {"beta": (1, 10), "k_p": (3, 10)}  # search: grid: its bounds are the grid's ends
    assert ctrl.tuning.on_bound == tuple(
        f"{k}_{'low' if getattr(c, k) == lo else 'high'}"
        for k, (lo, hi) in edges.items() if getattr(c, k) in (lo, hi))
    assert ctrl.tuning.report()["converged"] is None  # no search past the grid
    with pytest.raises(dataclasses.FrozenInstanceError):
        ctrl.tuning.select = "effort"  # type: ignore[misc]
    # Its run is the chosen grid run, bit for bit.
    m = simulate(setup).metrics()
    assert m["task_rmse_m"] == ctrl.tuning.chosen.task_rmse_m
    assert m["effort_minus_gravity_nm2s"] == ctrl.tuning.chosen.effort_minus_gravity_nm2s
    assert not any(name.startswith("tun") for name in ctrl.channels)  # logs nothing new


@pytest.mark.slow
def test_no_recursion_the_grid_runs_region(monkeypatch) -> None:
    names = []
    real_region, real_tuned = builtin.region, tuned.region_tuned

    def spy_region(ctx):
        names.append(ctx.name)
        return real_region(ctx)

    def spy_tuned(ctx):
        names.append(ctx.name)
        return real_tuned(ctx)

    monkeypatch.setattr(builtin, "region", spy_region)
    monkeypatch.setattr(tuned, "region_tuned", spy_tuned)
    build(scenario(**{"region_tuned.beta": "1", "region_tuned.k_x": "1"}))
    assert names == ["region_tuned", "region", "region"]
    # region_tuned asked for inside its own tuning is refused, never recursed into.
    with tuned._tuning(), pytest.raises(InvalidParameter, match="inside region_tuned"):
        tune(scenario())


@pytest.mark.slow
def test_robots_without_internal_task_regions_do_not_search_k_x(tuning) -> None:
    sc = scenario(**{"task_space.internal_regions": False, "task_space.k_x": 4.0,
                     "region_tuned.k_p": "10"})
    t = build(sc).controller.tuning
    assert [_key(r) for r in t.results] == [(1, 10, 4), (10, 10, 4)]
    assert t.grid["k_x"] is None and t.chosen.setting.k_x == 4.0 and t.k_x_inert is None


@pytest.mark.slow
def test_the_full_grid_mode_runs_the_product(tuning) -> None:
    t = tune(scenario(**{"region_tuned.k_x_search": "grid", "region_tuned.k_p": "10"}))
    assert [_key(r) for r in t.results] == [(1, 10, 1), (1, 10, 10), (10, 10, 1), (10, 10, 10)]
    same = {_key(r): r for r in tuning.results}
    for r in t.results:  # the runs the line search made too are the same runs
        if _key(r) in same:
            assert r == same[_key(r)]


@pytest.mark.parametrize("key, value, match", [
    ("region_tuned.beta", "1:x", "numbers > 0"), ("region_tuned.k_p", "0:1", "numbers > 0"),
    ("region_tuned.k_x", "1:1", "each once"), ("region_tuned.beta", "", "numbers > 0")])
def test_a_bad_grid_is_refused_before_any_run(monkeypatch, key, value, match) -> None:
    monkeypatch.setattr(tuned, "_run_in_process", lambda *a: pytest.fail("ran"))
    with pytest.raises(ElregionError, match=match):
        build(scenario(**{key: value}))


def test_a_grid_too_large_is_refused() -> None:
    many = ":".join(str(v) for v in range(1, 31))
    with pytest.raises(InvalidParameter, match="at most 500 settings"):
        tuned.check_params(RegionTunedParams(beta=many, k_p=many), None)


@pytest.mark.slow
def test_compare_reports_the_choice_under_params(tmp_path, tuning) -> None:
    out = tmp_path / "c.json"
    args = ["compare", "--controllers", "region,region_tuned", "--duration", "1", "--quiet",
            "--set", "singularities.samples=16"]
    for k, v in GRID.items():
        args += ["--set", f"{k}={v}"]
    ran = run(*args, "--json", str(out))
    assert ran.returncode == 0, ran.stderr
    data = json.loads(out.read_text())
    rows = {r["controller"]: r for r in data["results"]}
    assert "params" not in rows["region"]
    p = rows["region_tuned"]["params"]
    for k in ("beta", "eta", "k_p", "k_x", "best_effort", "best_rmse", "rmse_tolerance",
              "tuning_wall_time_s", "runs"):
        assert k in p, k
    assert p["beta"] == p["eta"] and len(p["runs"]) == 5 and p["engine"] == "in-process"
    assert p["on_bound"] == list(tuning.on_bound) and p["k_x_inert"] is True
    assert set(p["best_effort"]) >= {"beta", "k_p", "k_x", "task_rmse_m",
                                     "effort_minus_gravity_nm2s"}
    assert rows["region_tuned"]["metrics"]["task_rmse_m"] == p["task_rmse_m"]
    assert p["runs"] == [r.to_dict() for r in tuning.results]  # the module's tuning, cached
    ran = run(*args)  # the table, with the choice under it
    assert ran.returncode == 0, ran.stderr
    assert "region_tuned: beta = " in ran.stdout and "best_effort: beta = " in ran.stdout
    assert "from_cache = true" in ran.stdout
    sim = tmp_path / "s.json"  # simulate's report carries the same choice
    ran = run("simulate", "--controller", "region_tuned", *args[3:], "--json", str(sim))
    assert ran.returncode == 0, ran.stderr
    report = json.loads(sim.read_text())
    assert {k: report["params"][k] for k in ("beta", "k_p", "k_x")} == \
        {k: p[k] for k in ("beta", "k_p", "k_x")}


@pytest.mark.slow
def test_the_dask_path_with_one_worker_equals_the_in_process_path() -> None:
    pytest.importorskip("distributed")
    sc = scenario(**{"region_tuned.beta": "1:10", "region_tuned.k_p": "10",
                     "region_tuned.k_x": "1"})
    local = tune(sc, use_cache=False)
    dask = tune(sc, engine="dask", use_cache=False)
    assert local.engine == "in-process" and dask.engine == "dask"
    assert dask.results == local.results and dask.chosen == local.chosen
    assert dask.best_effort == local.best_effort
    # The search past the grid too: its batches mix β values and k_p values.
    sc = scenario(**{"region_tuned.search": "extend", "region_tuned.max_runs": 12})
    local, dask = tune(sc, use_cache=False), tune(sc, engine="dask", use_cache=False)
    assert len(local.results) == 12 and dask.results == local.results
    assert dask.report()["stopped_by"] == local.report()["stopped_by"]


# ----------------------------------------------------------------------------- the search
def _synthetic(beta_star=0.05, k_p_star=30.0, status=None, entries=None):
    """A run without a simulation: RMSE a bowl in log β and log k_p around (β*, k_p*).

    ``status(setting)`` and ``entries(setting)`` override the run's status and region entries.
    """
    import math

    calls = []

    def run(settings):
        calls.append(list(settings))
        out = []
        for s in settings:
            rmse = 1e-3 * (2.0 + math.log(s.beta / beta_star) ** 2
                           + 0.5 * math.log(s.k_p / k_p_star) ** 2)
            out.append(SettingResult(
                s, rmse, 100.0 * s.k_p, 10.0 * s.k_p, status(s) if status else "ok",
                effort_minus_gravity_window_nm2s=s.k_p,
                region_entries=entries(s) if entries else 0, exit_singular_region_s=0.05))
        return out

    return run, calls


def _tune_synthetic(monkeypatch, run, **keys):
    """``tune`` of the reference scenario's region_tuned section, with ``run`` for the runs."""
    monkeypatch.setattr(tuned, "_run_in_process", lambda base, settings: run(settings))
    sc = scenario(**{"region_tuned.search": "extend", "region_tuned.beta": "0.3:1:3:10",
                     "region_tuned.k_p": "1:2:3:5:10", **keys})
    return tune(sc, has_task_regions=False, use_cache=False)


def test_the_search_walks_past_the_grid_to_an_interior_optimum(monkeypatch) -> None:
    import math

    run, calls = _synthetic(beta_star=0.05, k_p_star=30.0)
    t = _tune_synthetic(monkeypatch, run)
    c, report = t.chosen.setting, t.report()
    # The grid first, as given (β outer, k_p inner), then the search from its corner.
    assert [(r.setting.beta, r.setting.k_p) for r in t.results[:20]] == \
        [(b, k) for b in (0.3, 1, 3, 10) for k in (1, 2, 3, 5, 10)]
    assert t.results[20].setting not in {r.setting for r in t.results[:20]}
    # Within a step of the resolution (1.1) of the true optimum, inside both bounds.
    assert abs(math.log(c.beta / 0.05)) < math.log(1.1) and abs(math.log(c.k_p / 30)) < \
        math.log(1.1)
    assert report["on_bound"] == [] and report["interior"] is True and report["converged"]
    assert set(report["stopped_by"].values()) == {"higher RMSE"}
    assert t.chosen == min(t.results, key=lambda r: r.task_rmse_m) == t.best_rmse
    assert report["settings_run"] == len(t.results) <= 60
    assert len({(r.setting.beta, r.setting.k_p) for r in t.results}) == len(t.results)
    assert "on " not in repr(t).split("RMSE")[-1]
    again = _tune_synthetic(monkeypatch, _synthetic(beta_star=0.05, k_p_star=30.0)[0])
    assert again.results == t.results  # deterministic, run for run


def test_the_search_says_when_it_stopped_on_a_bound(monkeypatch) -> None:
    run, _ = _synthetic(beta_star=1e-4, k_p_star=5.0)  # the best β lies below the bound
    t = _tune_synthetic(monkeypatch, run, **{"region_tuned.beta_bounds": [0.01, 100.0]})
    report = t.report()
    assert t.chosen.setting.beta == 0.01 and report["on_bound"] == ["beta_low"]
    assert report["stopped_by"]["beta_low"] == "bound" and report["interior"] is False
    assert "on beta_low" in repr(build_free_repr(t))


def build_free_repr(t):
    """A TunedRegion's repr without building one: the text its __repr__ makes from ``t``."""
    class Fake:
        tuning = t
        model = type("M", (), {"name": "exo2dof"})()

    return TunedRegion.__repr__(Fake())  # type: ignore[arg-type]


def test_the_search_stops_at_chatter_and_at_the_region_rule(monkeypatch) -> None:
    run, _ = _synthetic(beta_star=0.05, k_p_star=30.0,
                        status=lambda s: "chattering" if s.k_p > 15.0 else "ok",
                        entries=lambda s: 2 if s.beta < 0.2 else 0)
    t = _tune_synthetic(monkeypatch, run)
    c, report = t.chosen.setting, t.report()
    assert c.k_p <= 15.0 and c.beta >= 0.2 and report["interior"] is True
    assert report["stopped_by"]["k_p_high"] == "chattering"
    assert report["stopped_by"]["beta_low"] == "enters the regions more often"
    assert report["eligible_region_entries"] == 0 and report["chattering"] > 0
    # Without the region rule the same search goes on down in β.
    free = _tune_synthetic(monkeypatch, run, **{"region_tuned.keep_out": False})
    assert free.chosen.setting.beta < 0.2 and free.eligible_entries is None


def test_the_search_keeps_to_its_budget_and_a_held_coordinate(monkeypatch) -> None:
    run, calls = _synthetic()
    t = _tune_synthetic(monkeypatch, run, **{"region_tuned.max_runs": 24})
    assert len(t.results) == 24 == sum(map(len, calls)) and t.report()["converged"] is False
    assert "budget" in t.report()["stopped_by"].values()  # a neighbour it had no run left for
    held = _tune_synthetic(monkeypatch, _synthetic()[0], **{"region_tuned.beta": "1"})
    assert {r.setting.beta for r in held.results} == {1.0}
    assert set(held.report()["stopped_by"]) == {"k_p_low", "k_p_high"}
    grid = _tune_synthetic(monkeypatch, _synthetic()[0], **{"region_tuned.search": "grid"})
    assert len(grid.results) == 20 and grid.report()["on_bound"] == ["beta_low", "k_p_high"]


def test_grid_values_outside_the_bounds_are_refused(monkeypatch) -> None:
    monkeypatch.setattr(tuned, "_run_in_process", lambda *a: pytest.fail("ran"))
    with pytest.raises(InvalidParameter, match="within region_tuned.beta_bounds"):
        tune(scenario(**{"region_tuned.search": "extend", "region_tuned.beta": "0.001:1"}),
             has_task_regions=False, use_cache=False)


@pytest.mark.slow
def test_on_the_reference_case_the_search_converges_inside_its_bounds() -> None:
    """The exoskeleton's 20 s reference case: the grid's corner is not the answer."""
    sc, _ = load_scenario(None)
    t = tune(apply_overrides(sc, {"controller": "region_tuned"}), use_cache=False)
    report = t.report()
    assert report["converged"] is True and report["on_bound"] == [] and report["interior"]
    grid = [r for r in t.results[:20] if r.ok]
    assert t.chosen.task_rmse_m < min(r.task_rmse_m for r in grid)
    assert len(t.results) <= 60 and t.chosen.status == "ok"
    # Chosen by the rule: not chattering, not saturated, out of the region like the grid's best.
    assert t.chosen.region_entries == 0 and t.chosen.exit_singular_region_s < 0.1
    # Its run is the chosen run, bit for bit.
    m = simulate(build(apply_overrides(sc, {"controller": "region", **t.chosen.setting.overrides()
                                            }))).metrics()
    assert m["task_rmse_m"] == t.chosen.task_rmse_m
    assert m["effort_minus_gravity_window_nm2s"] == t.chosen.effort_minus_gravity_window_nm2s
