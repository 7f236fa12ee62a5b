"""Parameter sweeps: grid parsing, seeds, the CSV, resume, and runs on a 2-worker LocalCluster.

The cluster is started once for the module; the runs are 1 s exoskeleton runs of the default
preset (about 0.7 s each, plus about 2 s per worker for the singular sets, once).
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from elregion import sweep
from elregion.cli import _Parser
from elregion.config import ALIASES, apply_overrides, load_scenario
from elregion.exceptions import ConfigError, ElregionError, InvalidOutputPath
from elregion.sim import build, simulate
from elregion.sweep import (
    METRICS,
    SweepDefinition,
    SweepInterrupted,
    parse_grid,
    parse_param,
    read_sweep_csv,
    run_sweep,
    sample_draw,
    summarise,
    write_sweep_csv,
)
from tests.conftest import BOOM

distributed = pytest.importorskip("distributed")

# The main sweep: 3 b_E (one invalid) x 2 mass errors x 2 samples = 12 rows, 8 of them runs.
PARAMS = ["b_E=-1,0.2,0.26", "mass_error=0,0.2", "duration=1"]
SAMPLES = 2
SEED = 7


def definition(params=PARAMS, samples=SAMPLES, seed=SEED, **kw) -> SweepDefinition:
    scenario, preset = load_scenario(None, None)
    return SweepDefinition(scenario, preset, parse_grid(params), samples=samples, seed=seed,
                           **kw)


def data_rows(path: Path) -> list[dict[str, str]]:
    lines = [ln for ln in path.read_text().splitlines(keepends=True) if not ln.startswith("#")]
    return list(csv.DictReader(io.StringIO("".join(lines))))


def without_run_time(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    return [{k: v for k, v in r.items() if k != "run_time_s"} for r in rows]


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0")
    c = distributed.Client(cluster)
    try:
        yield c
    finally:
        c.close()
        cluster.close()


@pytest.fixture(scope="module")
def full(client, tmp_path_factory):
    """The main sweep, run once: (definition, outcome, csv path)."""
    out = tmp_path_factory.mktemp("sweep") / "full.csv"
    d = definition()
    outcome = run_sweep(d, out, client=client)
    return d, outcome, out


# ----------------------------------------------------------------------------- parsing
def test_parse_param_types_by_field() -> None:
    assert parse_param("b_E=0.2,0.26") == sweep.GridParam("b_E", "regions.b_external",
                                                          (0.2, 0.26))
    assert parse_param("K2=20:10,30:15,25").values == ((20.0, 10.0), (30.0, 15.0), 25.0)
    assert parse_param("afrbc.K2=null").values == (None,)
    assert parse_param("N=2,4").values == (2, 4)
    assert parse_param("mass_error=0,1e-1").values == (0.0, 0.1)  # floats, whatever typed
    assert parse_param("push_max=6,inf").values == (6.0, math.inf)
    assert parse_param("regions.normalized=true,FALSE").values == (True, False)
    assert parse_param("regions.tuning=region,off").values == ("region", "off")
    assert parse_param(" q0 = -0.5:0.05 ").values == ((-0.5, 0.05),)
    assert {parse_param(f"{a}=1").key for a in ALIASES} == set(ALIASES.values())


@pytest.mark.parametrize(("text", "fragment"), [
    ("b_e=1", "did you mean"),
    ("foo=1", "unknown parameter 'foo'"),
    ("afrbc.nope=1", "unknown parameter 'afrbc.nope'"),
    ("afrbc=1", "is a section"),
    ("b_E", "expected NAME=VALUES"),
    ("=1", "expected NAME=VALUES"),
    ("b_E=", "empty value"),
    ("b_E=0.2,,0.3", "empty value"),
    ("b_E=0.2;0.3", "not a number"),
    ("K2=20:x", "'x' is not a number"),
    ("K2=[20,10]", "not a number"),
    ("b_E=nan", "NaN"),
    ("regions.normalized=yes", "true or false"),
    ("b_E=null", "null is not allowed"),
    ("seed=1,2", "use --seed N"),
])
def test_parse_param_refuses_bad_input(text: str, fragment: str) -> None:
    with pytest.raises(ConfigError, match=None) as e:
        parse_param(text)
    assert fragment in str(e.value)
    assert "\n" not in str(e.value)


def test_parse_grid_refuses_one_key_twice() -> None:
    with pytest.raises(ConfigError, match="give each parameter once"):
        parse_grid(["K2=1", "afrbc.K2=2"])


def test_grid_order_runs_and_fingerprint() -> None:
    d = definition(["b_E=0.2,0.3", "K2=20:10,30:15,40:20"], samples=3)
    assert d.n_runs == 18
    assert d.points[:2] == [{"b_E": 0.2, "K2": (20.0, 10.0)}, {"b_E": 0.2, "K2": (30.0, 15.0)}]
    assert d.index(1, 2) == 5
    # Equal definitions, equal prints; any change of what decides the rows changes it.
    assert definition().fingerprint() == definition(
        ["b_E=-1.0,0.2,0.26", "mass_error=0.0,0.2", "duration=1.0"]).fingerprint()
    prints = {definition().fingerprint(), definition(seed=8).fingerprint(),
              definition(samples=3).fingerprint(), definition(q0_spread=0.1).fingerprint(),
              definition(PARAMS[:2] + ["duration=2"]).fingerprint()}
    assert len(prints) == 5
    scenario, preset = load_scenario(None, "ideal")
    assert SweepDefinition(scenario, preset, parse_grid(PARAMS), SAMPLES,
                           SEED).fingerprint() not in prints
    with pytest.raises(ConfigError, match="samples"):
        definition(samples=0)
    with pytest.raises(ConfigError, match="spread"):
        definition(q0_spread=-0.1)


def test_sample_draw_is_seedsequence_spawn_keyed_by_sample() -> None:
    children = np.random.SeedSequence(SEED).spawn(4)
    for j, child in enumerate(children):
        rng = np.random.default_rng(child)
        draw = sample_draw(SEED, j, 2)
        assert draw.seed == int(rng.integers(0, 2**31 - 1))
        np.testing.assert_array_equal(draw.offset, rng.uniform(-1, 1, size=2))
        assert sample_draw(SEED, j, 0).seed == draw.seed  # independent of the joint count
    assert len({sample_draw(SEED, j, 2).seed for j in range(4)}) == 4
    assert sample_draw(SEED + 1, 0, 2).seed != sample_draw(SEED, 0, 2).seed


# ----------------------------------------------------------------------------- the sweep
def test_sweep_rows_statuses_and_csv(full) -> None:
    d, outcome, out = full
    assert outcome.complete and not outcome.interrupted and outcome.kept == []
    assert outcome.ran == list(range(12))
    rows = outcome.rows
    assert [(r["point"], r["sample"]) for r in rows] == [(p, s) for p in range(6)
                                                         for s in range(2)]
    failed = [r for r in rows if r["status"] == "failed"]
    assert {r["b_E"] for r in failed} == {-1.0} and len(failed) == 4
    assert all("regions.b_external" in r["error"] and "> 0" in r["error"] for r in failed)
    assert all(r["task_rmse_m"] is None and r["q0_rad"] is None for r in failed)
    ok = [r for r in rows if r["b_E"] != -1.0]
    assert all(r["status"] == "ok" and r["error"] == "" for r in ok)
    assert all(r["diverged_at_s"] is None and r["diverged"] is False for r in ok)
    assert all(math.isfinite(r[k]) for r in ok for k in METRICS if k not in (
        "diverged", "exit_singular_region_s", "orientation_rmse_rad",
        "orientation_max_error_rad"))
    assert all(r["orientation_rmse_rad"] is None for r in ok)  # a position task
    # Common random numbers: sample j has the same seed and start in every setting, within
    # the spread of the scenario's q0 = [-0.5, 0.05].
    for j in range(SAMPLES):
        same = [r for r in ok if r["sample"] == j]
        assert len({r["seed"] for r in same}) == 1 and same[0]["seed"] == sample_draw(
            SEED, j, 2).seed
        assert len({tuple(r["q0_rad"]) for r in same}) == 1
        np.testing.assert_allclose(same[0]["q0_rad"], [-0.5, 0.05], atol=0.05)
    assert ok[0]["q0_rad"] != ok[1]["q0_rad"]
    # The CSV: two comment lines, the columns, the rows; read back exactly.
    text = out.read_text().splitlines()
    assert text[0].startswith(f"# elregion sweep v{sweep.FORMAT_VERSION}; fingerprint "
                              + d.fingerprint())
    assert text[1].startswith("# definition {")
    assert text[2].split(",") == sweep.columns(d)
    assert len(data_rows(out)) == 12
    kept = read_sweep_csv(out, d)
    assert sorted(kept) == [d.index(r["point"], r["sample"]) for r in ok]
    assert [kept[i] for i in sorted(kept)] == ok
    assert not list(out.parent.glob(".*part*"))


def test_sweep_rows_match_runs_one_by_one(full) -> None:
    """(a) A row is the run of its scenario with its seed and q0, done in-process."""
    d, outcome, _ = full
    base, preset = d.scenario, d.preset
    ok = [r for r in outcome.rows if r["status"] == "ok"]
    for row in (ok[0], ok[3], ok[-1]):
        scenario = apply_overrides(base, {"b_E": row["b_E"], "mass_error": row["mass_error"],
                                          "duration": 1, "q0": row["q0_rad"],
                                          "seed": row["seed"]})
        metrics = simulate(build(scenario, preset)).metrics()
        assert {k: row[k] for k in METRICS} == metrics  # bit-identical


def test_worker_side_failure_is_a_row_and_samples_1_runs_the_scenario(client) -> None:
    """(b) A setting that passes validation but fails in build (q0 of 3 joints) is a row."""
    d = definition(["q0=-0.4:0.1,0:0:0", "duration=1"], samples=1, seed=None)
    outcome = run_sweep(d, None, client=client)
    good, bad = outcome.rows
    assert bad["status"] == "failed" and "q0" in bad["error"] and bad["run_time_s"] > 0
    assert good["status"] == "ok"
    assert good["seed"] == d.scenario.seed and good["q0_rad"] == [-0.4, 0.1]  # as configured
    scenario = apply_overrides(d.scenario, {"q0": [-0.4, 0.1], "duration": 1})
    assert {k: good[k] for k in METRICS} == simulate(build(scenario, d.preset)).metrics()


def test_invalid_settings_fail_without_starting_a_cluster(monkeypatch) -> None:
    """(b) An odd N fails validation: its rows are failed, and nothing needs to run."""
    monkeypatch.setattr(sweep, "_start_client", _no_cluster)
    outcome = run_sweep(definition(["N=3,5", "duration=1"], samples=2), None)
    assert [r["status"] for r in outcome.rows] == ["failed"] * 4
    assert all("must be even" in r["error"] for r in outcome.rows)
    summary = summarise(outcome.rows, definition(["N=3,5", "duration=1"], samples=2))
    assert summary.best_rmse is None and summary.counts["failed"] == 4
    text = summary.text()
    assert "no ok run" in text and "failed x2: regions.N: 3 must be even" in text


def test_seed_counts_with_one_sample_and_rows_keep_their_identity(client, tmp_path) -> None:
    """--seed with --samples 1 draws the runs: same seed, same rows; other seed, other rows."""
    params = ["mass_error=0,0.2", "duration=0.2"]
    runs = {seed: run_sweep(definition(params, samples=1, seed=seed), None, client=client).rows
            for seed in (0, 5)}
    again = run_sweep(definition(params, samples=1, seed=5), None, client=client).rows
    assert without_run_time(again) == without_run_time(runs[5])
    for a, b in zip(runs[0], runs[5]):
        assert a["status"] == b["status"] == "ok"
        assert a["seed"] != b["seed"] and a["q0_rad"] != b["q0_rad"]
        assert a["task_rmse_m"] != b["task_rmse_m"]
    # Sample 0 is the same whatever the number of samples; and common to both settings.
    assert {r["seed"] for r in runs[5]} == {sample_draw(5, 0, 2).seed}
    assert definition(params, samples=1, seed=5).run_seed(0) == runs[5][0]["seed"]
    # No --seed: as configured (the scenario's own seed); with samples > 1 that is seed 0.
    assert definition(params, samples=1, seed=None).run_seed(0) == load_scenario(
        None, None)[0].seed
    assert definition(params, samples=3, seed=None) == definition(params, samples=3, seed=0)
    assert len({definition(params, samples=1, seed=s).fingerprint() for s in (None, 0, 5)}) == 3
    # Resume: a row deleted from the CSV is redrawn identically.
    d = definition(params, samples=1, seed=5)
    path = tmp_path / "seeded.csv"
    write_sweep_csv(path, d, runs[5])
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:-1]))
    resumed = run_sweep(d, path, client=client)
    assert resumed.ran == [1] and resumed.kept == [0]
    assert without_run_time(resumed.rows) == without_run_time(runs[5])




def test_diverged_row_has_its_time_and_error(client, tmp_path) -> None:
    cfg = tmp_path / "boom.yaml"
    cfg.write_text(BOOM)
    scenario, preset = load_scenario(cfg, None)
    d = SweepDefinition(scenario, preset, parse_grid(["duration=0.05"]))
    out = tmp_path / "boom.csv"
    (row,) = run_sweep(d, out, client=client).rows
    alone = simulate(build(apply_overrides(scenario, {"duration": 0.05}), preset))
    assert alone.diverged and row["status"] == "diverged" and row["diverged"] is True
    assert row["diverged_at_s"] == alone.diverged_at
    assert row["error"] == f"diverged at t = {alone.diverged_at:.4g} s: a joint speed above " \
                           "10000 rad/s or a non-finite state after the last logged sample"
    assert {k: row[k] for k in METRICS} == alone.metrics()
    assert read_sweep_csv(out, d) == {0: row}  # kept on resume, time and error included
    assert data_rows(out)[0]["diverged_at_s"] == repr(alone.diverged_at)
    assert summarise([row], d).counts == {"ok": 0, "diverged": 1, "failed": 0}


def test_divergence_error_names_a_non_finite_sample() -> None:
    from types import SimpleNamespace

    finite = np.zeros((3, 2))
    bad = finite.copy()
    bad[-1, 1] = np.nan
    result = SimpleNamespace(diverged_at=0.059, tau_cmd=bad, q=finite, dq=finite)
    assert sweep._divergence_error(result) == "diverged at t = 0.059 s: non-finite torque " \
                                              "or state"


def _no_cluster(*args, **kwargs):
    raise AssertionError("a cluster was started")


def test_resume_reruns_only_missing_rows(full, client, tmp_path) -> None:
    """(c) Rows deleted from the CSV (and failed rows) are run again; the rest are kept."""
    d, outcome, out = full
    partial = tmp_path / "partial.csv"
    lines = out.read_text().splitlines(keepends=True)
    header, body = lines[:3], lines[3:]
    removed = {5, 6, 11}  # (2, 1), (3, 0), (5, 1): ok rows
    partial.write_text("".join(header + [ln for i, ln in enumerate(body) if i not in removed]))
    again = run_sweep(d, partial, client=client)
    failed = {i for i, r in enumerate(outcome.rows) if r["status"] == "failed"}
    assert again.ran == sorted(removed | failed)
    assert again.kept == sorted(set(range(12)) - removed - failed)
    new_body = partial.read_text().splitlines(keepends=True)[3:]
    for i in again.kept:  # kept rows are the same bytes, run time included
        assert new_body[i] == body[i]
    assert partial.read_text().splitlines()[:3] == out.read_text().splitlines()[:3]
    assert without_run_time(data_rows(partial)) == without_run_time(data_rows(out))


def test_complete_csv_starts_no_cluster(full, tmp_path, monkeypatch) -> None:
    """Every ok row kept; the failed settings are retried, fail validation again, run nothing."""
    d, outcome, out = full
    copy = tmp_path / "copy.csv"
    shutil.copy(out, copy)
    monkeypatch.setattr(sweep, "_start_client", _no_cluster)
    again = run_sweep(d, copy)
    assert again.ran == [0, 1, 2, 3] and again.kept == list(range(4, 12))
    assert copy.read_text() == out.read_text()


def test_refuses_another_sweeps_or_a_foreign_file(full, tmp_path) -> None:
    d, _, out = full
    other = tmp_path / "other.csv"
    shutil.copy(out, other)
    before = other.read_bytes()
    with pytest.raises(InvalidOutputPath, match="different sweep"):
        read_sweep_csv(other, definition(seed=SEED + 1))
    foreign = tmp_path / "notes.csv"
    foreign.write_text("a,b\n1,2\n")
    with pytest.raises(InvalidOutputPath, match="not an elregion sweep CSV"):
        run_sweep(d, foreign)
    assert other.read_bytes() == before and foreign.read_text() == "a,b\n1,2\n"


def test_edited_failed_or_malformed_rows_are_run_again(full, tmp_path) -> None:
    d, outcome, out = full
    lines = out.read_text().splitlines(keepends=True)
    body = lines[3:]
    body[4] = body[4].replace(",0.2,0.0,1.0,", ",0.25,0.0,1.0,", 1)  # parameter edited
    body[5] = body[5].replace(",ok,", ",bogus,")
    body[7] = "7,1,garbage\n"
    path = tmp_path / "edited.csv"
    path.write_text("".join(lines[:3] + body))
    kept = read_sweep_csv(path, d)
    assert sorted(kept) == [6, 8, 9, 10, 11]


def test_ctrl_c_keeps_finished_rows_and_resumes(client, full, tmp_path) -> None:
    d, outcome, out = full
    path = tmp_path / "interrupted.csv"
    seen = []

    def progress(p: sweep.SweepProgress) -> None:
        seen.append(p)
        if p.counts["ok"] >= 2:
            raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted) as e:
        run_sweep(d, path, client=client, progress=progress)
    partial = e.value.outcome
    assert partial.interrupted and not partial.complete
    assert isinstance(e.value, KeyboardInterrupt)
    assert len(data_rows(path)) == len(partial.rows) >= 6  # 4 failed + 2 ok
    assert client.status == "running"
    again = run_sweep(d, path, client=client)
    assert again.complete and set(again.kept) == {
        i for i, r in enumerate(partial.rows) if r["status"] == "ok"}
    assert without_run_time(data_rows(path)) == without_run_time(data_rows(out))


# ----------------------------------------------------------------------------- command line
def parser() -> argparse.ArgumentParser:
    top = _Parser(prog="elregion")
    sub = top.add_subparsers(dest="command", parser_class=_Parser)
    sweep.add_parser(sub)
    return top


def test_cli_one_worker_gives_the_same_rows(full, tmp_path, capsys) -> None:
    """(e) A 1-worker LocalCluster (made by cmd_sweep) writes the rows of the 2-worker one."""
    _, _, out = full
    csv_path, png = tmp_path / "one.csv", tmp_path / "tradeoff.png"
    args = parser().parse_args([
        "sweep", *[a for p in PARAMS for a in ("--param", p)], "--samples", str(SAMPLES),
        "--seed", str(SEED), "--workers", "1", "--out", str(csv_path), "--plot", str(png)])
    assert args.func is sweep.cmd_sweep
    assert args.func(args) == 0
    assert csv_path.read_text().splitlines()[:3] == out.read_text().splitlines()[:3]
    assert without_run_time(data_rows(csv_path)) == without_run_time(data_rows(out))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*part*"))
    text = capsys.readouterr().out
    assert "12 of 12 runs: 8 ok, 0 diverged, 4 failed" in text
    assert "best RMSE" in text and "best effort" in text and "failed x4" in text


def test_cli_on_an_existing_scheduler_gives_the_local_rows(client, tmp_path) -> None:
    """--scheduler ADDRESS: the rows of the same sweep run on the local cluster."""
    params = ["b_E=-1,0.2", "duration=0.3"]
    local = tmp_path / "local.csv"
    run_sweep(definition(params, samples=1, seed=3), local, client=client)
    remote = tmp_path / "remote.csv"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster:
        args = parser().parse_args([
            "sweep", *[a for p in params for a in ("--param", p)], "--seed", "3",
            "--scheduler", cluster.scheduler_address, "--out", str(remote), "--quiet"])
        assert args.func(args) == 0
        assert cluster.scheduler.tasks == {}  # the sweep's client released its tasks
    assert remote.read_text().splitlines()[:3] == local.read_text().splitlines()[:3]
    rows = without_run_time(data_rows(remote))
    assert rows == without_run_time(data_rows(local))
    assert [r["status"] for r in rows] == ["failed", "ok"]


@pytest.mark.parametrize(("argv", "fragment"), [
    (["--param", "nope=1", "--out", "{tmp}/x.csv"], "unknown parameter 'nope'"),
    (["--param", "K2=20:ten", "--out", "{tmp}/x.csv"], "'ten' is not a number"),
    (["--param", "b_E=0.2", "--out", "{tmp}/missing/x.csv"], "does not exist"),
    (["--param", "b_E=0.2", "--out", "{tmp}/x.csv", "--plot", "{tmp}/missing/p.png"],
     "does not exist"),
    (["--param", "b_E=0.2", "--out", "{tmp}/x.csv", "--preset", "nope"], "unknown preset"),
    (["--param", "b_E=0.2", "--out", "{tmp}/notes.csv"], "not an elregion sweep CSV"),
])
def test_cli_refuses_bad_input_before_starting(argv, fragment, tmp_path, monkeypatch) -> None:
    """(d) Bad names, values and folders are ElregionErrors (exit 2 in the CLI), not runs."""
    monkeypatch.setattr(sweep, "_start_client", _no_cluster)
    monkeypatch.setattr(sweep, "run_sweep", _no_cluster)
    (tmp_path / "notes.csv").write_text("a,b\n")
    args = parser().parse_args(["sweep", *[a.format(tmp=tmp_path) for a in argv]])
    with pytest.raises(ElregionError) as e:
        args.func(args)
    assert fragment in str(e.value) and "\n" not in str(e.value)
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.parametrize("argv", [
    ["--out", "x.csv"],
    ["--param", "b_E=0.2"],
    ["--param", "b_E=0.2", "--out", "x.csv", "--samples", "0"],
    ["--param", "b_E=0.2", "--out", "x.csv", "--seed", "-1"],
    ["--param", "b_E=0.2", "--out", "x.csv", "--q0-spread", "nan"],
    ["--param", "b_E=0.2", "--out", "x.csv", "--workers", "2", "--scheduler", "tcp://h:1"],
])
def test_parser_errors_exit_2(argv, capsys) -> None:
    with pytest.raises(SystemExit) as e:
        parser().parse_args(["sweep", *argv])
    assert e.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_help_documents_the_value_syntax(capsys) -> None:
    with pytest.raises(SystemExit):
        parser().parse_args(["sweep", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "K2=20:10,30:15 is [20, 10] then [30, 15]" in text
    assert "SeedSequence" in text and "q0_rad" in text and "diverged_at_s" in text
    assert "--samples 1 keeps each setting as configured (the config's own noise seed" in text


# ----------------------------------------------------------------------------- summary, plot
def test_summary_ranks_points_by_mean_over_ok_samples(full, tmp_path) -> None:
    d, outcome, _ = full
    summary = summarise(outcome.rows, d)
    assert summary.counts == {"ok": 8, "diverged": 0, "failed": 4}
    assert summary.varying == ["b_E", "mass_error"]
    means = {}
    for p in range(2, 6):
        group = [r for r in outcome.rows if r["point"] == p]
        means[p] = (np.mean([r["task_rmse_m"] for r in group]),
                    np.mean([r["effort_nm2s"] for r in group]))
    assert summary.best_rmse.point == min(means, key=lambda p: means[p][0])
    assert summary.best_effort.point == min(means, key=lambda p: means[p][1])
    assert summary.best_rmse.rmse_m == pytest.approx(min(m[0] for m in means.values()))
    assert summary.label(summary.points[0]) == "b_E=-1, mass_error=0"
    png = sweep.plot_tradeoff(summary, tmp_path / "t.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(InvalidOutputPath):
        sweep.plot_tradeoff(summary, tmp_path / "missing" / "t.png")


def test_write_sorts_rows_and_reads_back_bit_exact(full, tmp_path) -> None:
    d, outcome, out = full
    path = tmp_path / "shuffled.csv"
    rows = list(outcome.rows)
    np.random.default_rng(0).shuffle(rows)  # any completion order
    write_sweep_csv(path, d, rows)
    assert path.read_text() == out.read_text()
    back = read_sweep_csv(path, d)
    assert all(back[i] == outcome.rows[i] for i in back)  # floats through repr: exact
