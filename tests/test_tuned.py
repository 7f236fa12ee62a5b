"""region_tuned: the fixed-coefficient baseline tuned on the scenario by a grid of region runs.

Tiny grids and 1 s runs of the exoskeleton (16 discovery starts, which find both of its sets).
"""

from __future__ import annotations

import dataclasses
import json

import pytest

from elregion.assembly import DiscoveryCache, build
from elregion.config import apply_overrides, load_scenario
from elregion.controllers import builtin, tuned
from elregion.controllers.tuned import Setting, SettingResult, TunedRegion, _decide, tune
from elregion.exceptions import ElregionError, InvalidParameter
from elregion.params import RegionTunedParams
from elregion.sim import simulate
from tests.test_cli import run

GRID = {"region_tuned.beta": "1:10", "region_tuned.k_p": "3:10", "region_tuned.k_x": "1:10"}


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


@pytest.mark.slow
def test_the_choice_is_the_argmin_of_rmse_over_the_runs_made_by_hand(tuning, by_hand) -> None:
    t = tuning
    # The line search: the 2 x 2 beta x k_p grid at k_x = 1, then k_x = 10 at the best.
    assert [_key(r) for r in t.results][:4] == [(1, 3, 1), (1, 10, 1), (10, 3, 1), (10, 10, 1)]
    first = min(t.results[:4], key=lambda r: r.task_rmse_m).setting
    assert [_key(r) for r in t.results[4:]] == [(first.beta, first.k_p, 10.0)]
    assert all(r.setting.eta == r.setting.beta for r in t.results)
    for r in t.results:  # every grid run is exactly the run a user would make
        m = by_hand[_key(r)]
        assert r.status == "ok"
        assert (r.task_rmse_m, r.effort_minus_gravity_nm2s, r.torque_rate_nm_s) == (
            m["task_rmse_m"], m["effort_minus_gravity_nm2s"], m["torque_rate_nm_s"])
    best = min(t.results, key=lambda r: r.task_rmse_m)
    assert t.best_rmse == best and t.chosen == best and t.select == "rmse"
    assert best.task_rmse_m == min(m["task_rmse_m"] for m in by_hand.values())


@pytest.mark.slow
def test_the_effort_best_setting_within_the_tolerance(tuning, by_hand) -> None:
    t = tuning
    bound = min(m["task_rmse_m"] for m in by_hand.values()) * 1.02
    near = {k: m for k, m in by_hand.items() if m["task_rmse_m"] <= bound}
    assert _key(t.best_effort) == min(near, key=lambda k: near[k]["effort_minus_gravity_nm2s"])
    assert t.best_effort.task_rmse_m <= bound and t.rmse_tolerance == 0.02
    # From the cache, with other tolerances: all of the grid, or the best RMSE alone.
    wide = tune(scenario(**{"region_tuned.rmse_tolerance": 1.0}))
    assert wide.from_cache and wide.results == t.results
    assert wide.best_effort.effort_minus_gravity_nm2s == min(
        m["effort_minus_gravity_nm2s"] for m in by_hand.values()
        if m["task_rmse_m"] <= 2 * t.best_rmse.task_rmse_m)
    tight = tune(scenario(**{"region_tuned.rmse_tolerance": 0.0}))
    assert tight.best_effort.task_rmse_m == t.best_rmse.task_rmse_m


def test_decide_rules_on_synthetic_rows() -> None:
    def row(b, rmse, effort, status="ok"):
        return SettingResult(Setting(b, 1.0, 1.0), rmse, effort, 0.0, status)

    rows = [row(1, 0.0040, 50.0), row(2, 0.0030, 90.0), row(3, 0.00305, 60.0),
            row(4, 0.0031, 10.0), row(5, 0.0010, 1.0, "diverged"), row(6, 0.0030, 90.0)]
    best, frugal, chosen = _decide(rows, 0.02, "rmse")
    assert best is rows[1]  # the diverged row is never chosen; a tie goes to the first
    assert frugal is rows[2]  # 0.00305 <= 0.0030 * 1.02 < 0.0031
    assert chosen is best
    assert _decide(rows, 0.05, "effort")[2] is rows[3]
    with pytest.raises(InvalidParameter, match="none did"):
        _decide([row(1, None, None, "failed")], 0.02, "rmse")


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
    edges = {"beta": (1, 10), "k_p": (3, 10)}
    assert ctrl.tuning.on_edge == tuple(
        f"{k} {'lowest' if getattr(c, k) == lo else 'highest'}"
        for k, (lo, hi) in edges.items() if getattr(c, k) in (lo, hi))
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
    real_region, real_tuned = builtin.region, builtin.region_tuned

    def spy_region(ctx):
        names.append(ctx.name)
        return real_region(ctx)

    def spy_tuned(ctx):
        names.append(ctx.name)
        return real_tuned(ctx)

    monkeypatch.setattr(builtin, "region", spy_region)
    monkeypatch.setattr(builtin, "region_tuned", spy_tuned)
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
    assert p["on_grid_edge"] == list(tuning.on_edge) and p["k_x_inert"] is True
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
