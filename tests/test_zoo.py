"""elregion zoo: which robots, the status rule, the table and its JSON, one tiny run."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from elregion.cli import main
from elregion.exceptions import InvalidOutputPath, InvalidParameter, UnknownRobot
from elregion.robot.names import known_robot_names
from elregion.simulation.metrics import run_status as metrics_rule
from elregion.sweep.csvio import sidecar_path
from elregion.zoo import (
    CHATTER_STEP_RATIO,
    ORIENTATION_RMSE_LIMIT_RAD,
    POSITION_RMSE_LIMIT_M,
    SATURATION_FRACTION_LIMIT,
    LoadFailure,
    RobotInfo,
    RobotListing,
    list_robots,
    make_report,
    run_status,
    run_zoo,
    torque_ratio,
)
from elregion.zoo.command import zoo_definition
from elregion.zoo.report import NOT_RUN

UR = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)  # UR5's effort limits [N·m]


def _metrics(**over) -> dict:
    base = {"task_rmse_m": 0.002, "orientation_rmse_rad": 0.01,
            "max_abs_commanded_torque_nm": 100.0, "torque_rate_nm_s": 50.0,
            "time_in_singular_region_s": 0.0}
    return {**base, **over}


# ----------------------------------------------------------------------------- the robots
def test_robots_are_sorted_into_loadable_floating_and_failing() -> None:
    listing = list_robots(["exo2dof", "a1", "bravo7_gripper", "ur5"])
    assert listing.names == ["exo2dof", "ur5"]
    exo, ur5 = listing.loadable
    assert (exo.n, exo.task, exo.task_dim, exo.effort_limit_nm) == (2, "position", 2,
                                                                     (40.0, 40.0))
    assert (ur5.n, ur5.task, ur5.task_dim) == (6, "pose", 6)
    assert listing.floating == ("a1",)
    (failure,) = listing.failed
    assert failure.name == "bravo7_gripper"
    assert "bravo_finger2_link" in failure.reason and "\n" not in failure.reason


def test_every_known_robot_lands_in_exactly_one_pile() -> None:
    names = known_robot_names()
    listing = list_robots(names)
    piles = [*listing.names, *listing.floating, *(f.name for f in listing.failed)]
    assert sorted(piles) == sorted(names)
    assert {"ur5", "ur10", "panda", "kinova", "z1"} <= set(listing.names)
    assert {"a1", "talos", "anymal"} <= set(listing.floating)
    assert all(f.reason for f in listing.failed)


# ----------------------------------------------------------------------------- the status rule
def test_a_run_that_tracks_is_ok() -> None:
    assert run_status("ok", _metrics(), UR, pose=True) == ("ok", "")


@pytest.mark.parametrize(("over", "pose", "word"), [
    ({"task_rmse_m": 0.050}, True, "position RMSE 50 mm > 20 mm"),
    ({"task_rmse_m": POSITION_RMSE_LIMIT_M * 1.01}, False, "position RMSE"),
    ({"orientation_rmse_rad": 0.3}, True, "orientation RMSE 0.3 rad > 0.2 rad"),
    ({"task_rmse_m": None}, True, "no finite position RMSE"),
    ({"task_rmse_m": math.nan}, False, "no finite position RMSE"),
    ({"orientation_rmse_rad": None}, True, "no finite orientation RMSE"),
])
def test_a_run_that_does_not_track_is_never_ok(over, pose, word) -> None:
    status, reason = run_status("ok", _metrics(**over), UR, pose=pose)
    assert status == "failed_to_track"
    assert word in reason


@pytest.mark.parametrize(("over", "status", "word"), [
    ({"max_torque_ratio": 27.2}, "saturated", "commanded torque up to 27.2× a joint's limit"),
    ({"saturation_fraction": 0.037}, "saturated", "at its limit in 3.70% of the window"),
    ({"torque_step_ratio": 0.015, "torque_rate_nm_s": 791.0}, "chattering",
     "1.50% of a joint's limit per sample"),
])
def test_the_zoo_flags_saturation_and_chatter_by_the_shared_rule(over, status, word) -> None:
    assert run_status("ok", _metrics(**over), UR, pose=True) == \
        (status, metrics_rule(_metrics(**over), pose=True).reason)
    assert word in run_status("ok", _metrics(**over), UR, pose=True)[1]


def test_the_limits_themselves_are_still_ok() -> None:
    at = _metrics(task_rmse_m=POSITION_RMSE_LIMIT_M,
                  orientation_rmse_rad=ORIENTATION_RMSE_LIMIT_RAD, max_torque_ratio=1.0,
                  saturation_fraction=SATURATION_FRACTION_LIMIT,
                  torque_step_ratio=CHATTER_STEP_RATIO)
    assert run_status("ok", at, UR, pose=True)[0] == "ok"
    # A position task ignores the orientation; a robot without finite limits has no ratio.
    assert run_status("ok", _metrics(orientation_rmse_rad=None), UR, pose=False)[0] == "ok"
    huge = _metrics(max_abs_commanded_torque_nm=1e9)
    assert run_status("ok", huge, (math.inf, math.inf), pose=False)[0] == "ok"


def test_diverged_and_failed_are_kept_whatever_the_metrics() -> None:
    assert run_status("diverged", _metrics(), UR, pose=True)[0] == "diverged"
    assert run_status("failed", {}, UR, pose=True)[0] == "failed"


def test_torque_ratio_is_over_the_largest_finite_limit() -> None:
    assert torque_ratio(300.0, UR) == pytest.approx(2.0)
    assert torque_ratio(None, UR) is None
    # A joint without limit may be the one that commanded the most: no bound then.
    assert torque_ratio(300.0, (math.inf, 100.0)) is None
    assert torque_ratio(1.0, (math.inf,)) is None


# ----------------------------------------------------------------------------- the table
def _listing() -> RobotListing:
    return RobotListing((RobotInfo("ur5", 6, "pose", 6, UR),
                         RobotInfo("exo2dof", 2, "position", 2, (40.0, 40.0))),
                        ("a1", "talos"), (LoadFailure("broken", "no mass"),))


def test_the_report_joins_rows_sets_and_listing() -> None:
    rows = [
        {"robot": "ur5", "controller": "afrbc", "status": "ok", "error": "",
         **_metrics(task_rmse_m=0.05, max_abs_commanded_torque_nm=4087.0)},
        {"robot": "ur5", "controller": "dls", "status": "ok", "error": "", **_metrics()},
        {"robot": "exo2dof", "controller": "afrbc", "status": "diverged",
         "error": "diverged at t = 0.2 s: non-finite torque or state",
         **_metrics(orientation_rmse_rad=None)},
    ]
    sets = {"ur5": {"sets": 5, "external": 2, "internal": 3, "described": [], "error": ""}}
    report = make_report(_listing(), ["afrbc", "dls"], rows, sets, 10.0)
    data = json.loads(json.dumps(report.to_json(), allow_nan=False))
    assert [r["robot"] for r in data["robots"]] == ["ur5", "exo2dof"]
    ur5 = data["robots"][0]
    assert (ur5["n"], ur5["task"], ur5["task_dim"], ur5["singular_sets"]["sets"]) == \
        (6, "pose", 6, 5)
    afrbc = ur5["results"]["afrbc"]
    assert afrbc["status"] == "failed_to_track" and "50 mm" in afrbc["reason"]
    assert afrbc["torque_ratio"] == pytest.approx(4087.0 / 150.0)
    assert ur5["results"]["dls"]["status"] == "ok"
    exo = data["robots"][1]["results"]
    assert exo["afrbc"]["status"] == "diverged" and "t = 0.2 s" in exo["afrbc"]["reason"]
    assert exo["dls"]["status"] == NOT_RUN
    assert data["floating_base"] == ["a1", "talos"]
    assert data["failed_to_load"] == [{"robot": "broken", "reason": "no mass"}]
    assert data["counts"]["afrbc"] == {"ok": 0, "chattering": 0, "saturated": 0,
                                       "failed_to_track": 1, "diverged": 1, "failed": 0,
                                       NOT_RUN: 0}
    assert data["thresholds"]["position_rmse_m"] == POSITION_RMSE_LIMIT_M
    text = report.text()
    assert "5 (2E 3I)" in text and "pose·6" in text
    assert "ur5 · afrbc: failed_to_track: position RMSE 50 mm" in text
    assert "skipped: 2 floating-base robots" in text and "broken: no mass" in text


def test_the_zoo_is_a_sweep_of_robot_by_controller() -> None:
    d = zoo_definition(["exo2dof", "ur5"], ["afrbc", "servo"], 3.0)
    assert [p.name for p in d.grid] == ["robot", "controller"]
    assert d.points[1] == {"robot": "exo2dof", "controller": "servo"}
    assert d.n_runs == 4 and d.scenario.duration == 3.0
    assert d.scenario.mass_error == pytest.approx(0.2)  # the generic scenario
    assert d.fingerprint() != zoo_definition(["exo2dof", "ur5"], ["afrbc"], 3.0).fingerprint()


def test_a_zoo_with_scenario_keys_set_is_another_zoo() -> None:
    plain = zoo_definition(["exo2dof"], ["afrbc"], 3.0)
    kp = zoo_definition(["exo2dof"], ["afrbc"], 3.0, {"task_space.tune_kp": False})
    assert plain.scenario.task_space.tune_kp and not kp.scenario.task_space.tune_kp
    assert kp.scenario.duration == 3.0 and kp.scenario.mass_error == pytest.approx(0.2)
    assert kp.fingerprint() != plain.fingerprint()  # a CSV of the one does not resume the other


# ----------------------------------------------------------------------------- bad input
def test_bad_names_are_refused_before_anything_runs() -> None:
    with pytest.raises(UnknownRobot):
        run_zoo("ur5,nosuch")
    with pytest.raises(InvalidParameter, match="controller"):
        run_zoo("ur5", "afrbc,nosuch")
    with pytest.raises(InvalidParameter, match="--controllers"):
        run_zoo("ur5", ",")


@pytest.mark.parametrize("argv", [
    ["zoo", "--robots", "nosuch"],
    ["zoo", "--controllers", "nosuch"],
    ["zoo", "--out", "-"],
    ["zoo", "--workers", "0"],
    ["zoo", "--set", "nosuch=1"],
    ["zoo", "--set", "task_space.k_p=-1"],
])
def test_cli_bad_input_is_one_line_and_exit_2(argv, capsys) -> None:
    with pytest.raises(SystemExit) as e:
        raise SystemExit(main(argv))
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err


def test_only_floating_robots_run_nothing(capsys) -> None:
    assert main(["zoo", "--robots", "a1", "--quiet", "--json", "-"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["robots"] == [] and data["floating_base"] == ["a1"]


# ----------------------------------------------------------------------------- end to end
@pytest.mark.slow
def test_a_tiny_zoo_writes_the_sweep_csv_and_json_and_resumes(tmp_path, capsys) -> None:
    out, js = tmp_path / "zoo.csv", tmp_path / "zoo.json"
    argv = ["zoo", "--robots", "exo2dof,a1", "--controllers", "dls,servo", "--duration", "0.5",
            "--workers", "1", "--out", str(out), "--json", str(js)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "exo2dof" in text and "skipped: 1 floating-base robot" in text
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["robot"], r["controller"]) for r in rows] == [("exo2dof", "dls"),
                                                             ("exo2dof", "servo")]
    assert all(r["status"] == "ok" for r in rows)
    assert json.loads(sidecar_path(out).read_text())["format"] == "elregion sweep"
    data = json.loads(js.read_text())
    (exo,) = data["robots"]
    assert exo["robot"] == "exo2dof" and exo["n"] == 2 and exo["task"] == "position"
    assert exo["singular_sets"]["sets"] >= 1
    assert set(exo["results"]) == {"dls", "servo"}
    for r in exo["results"].values():
        assert r["status"] == "ok", r
        assert 0 < r["position_rmse_m"] < POSITION_RMSE_LIMIT_M
        assert r["orientation_rmse_rad"] is None and r["torque_ratio"] > 0
    assert data["floating_base"] == ["a1"]
    # The same zoo again: every row is kept, none is run.
    again = run_zoo(["exo2dof", "a1"], ["dls", "servo"], duration_s=0.5, out=out, workers=1)
    assert again.sweep.ran == [] and again.sweep.kept == [0, 1] and again.complete
    assert again.report.to_json()["robots"][0]["results"]["dls"] == exo["results"]["dls"]
    # Another zoo on the same CSV is refused, before any cluster starts.
    with pytest.raises(InvalidOutputPath, match="different sweep"):
        run_zoo(["exo2dof"], ["dls"], duration_s=0.5, out=out)


# ----------------------------------------------------------------------------- the families
def _robot_and_report(robot):
    from elregion.singular.discovery import find_singular_sets

    return robot, find_singular_sets(robot, progress=False)


@pytest.fixture(scope="module")
def exo():
    from elregion import Robot

    return _robot_and_report(Robot.from_name("exo2dof"))


@pytest.fixture(scope="module")
def ur5():
    from elregion import Robot

    return _robot_and_report(Robot.from_name("ur5"))


def _cases(robot, report, **kw):
    from elregion.zoo.singular import singular_cases

    args = {"b_external": math.pi / 12, "b_internal": math.pi / 12, "limit_band": 0.1, **kw}
    return singular_cases(robot, report, **args)


def _reference(robot, case):
    from elregion.scenario.config import apply_overrides, load_scenario
    from elregion.trajectories import make_trajectory

    sc, _ = load_scenario("generic")
    sc = apply_overrides(sc, {"robot": robot.name, **case.overrides})
    return sc, make_trajectory(robot, sc.trajectory)


@pytest.mark.parametrize("which", ["exo", "ur5"])
def test_every_singular_set_gets_its_scenarios(which, request) -> None:
    from elregion.zoo.singular import set_label

    robot, report = request.getfixturevalue(which)
    cases = _cases(robot, report)
    assert len(cases) == 2 * len(report.sets) and report.sets
    for s, (through, start) in zip(report.sets, zip(cases[::2], cases[1::2])):
        assert through.set == start.set == set_label(s)
        assert through.family == start.family == "singular"
        # A set that bounds the workspace is approached; one that bounds nothing is crossed
        # (or, where a limit cuts it, approached).
        if s.boundary == "none":
            assert through.scenario in ("pass_through", "approach")
        else:
            assert through.scenario == "approach"
        assert start.scenario == "start_inside"
    kinds = {c.scenario for c in cases if not c.skipped}
    assert {"approach", "start_inside"} <= kinds
    if which == "ur5":  # its wrist sets bound nothing: the references cross them
        assert "pass_through" in kinds
        assert [c.set for c in cases if c.skipped] == ["internal: elbow_joint = π"] * 2 or \
            all(not c.skipped for c in cases)


@pytest.mark.parametrize("which", ["exo", "ur5"])
def test_singular_references_go_there_within_limits_and_hold(which, request) -> None:
    from elregion.regions import MeasureRegion, make_regions
    from elregion.simulation.build import GRAVITY_SHARE, check_within_limits
    from elregion.zoo.singular import FAR_RHO, FREQUENCY_HZ, NEAR_RHO, OTHER_CLEARANCE

    robot, report = request.getfixturevalue(which)
    regions = make_regions(robot, report, b_external=math.pi / 12, b_internal=math.pi / 12)
    own = {f"{s.kind}: {s.describe()}": next(r for r in regions if any(m is s for m in r.sets))
           for s in report.sets}
    limit = np.asarray(robot.effort)
    t = np.linspace(0.0, 1.0 / FREQUENCY_HZ, 201)
    for case in (c for c in _cases(robot, report) if not c.skipped and c.set):
        _, traj = _reference(robot, case)
        check_within_limits(robot, traj)  # raises if it leaves the joint limits
        qs = traj(t)[0]
        region = own[case.set]
        rho = region.rho_of_states(qs)
        assert float(np.min(rho)) == pytest.approx(case.reference_min_rho, abs=0.02)
        assert all(np.all(np.abs(robot.gravity(q)) <= GRAVITY_SHARE * limit + 1e-9)
                   for q in qs[::10])
        # Clear of every other set's region (a coupled one on σ_min lights up on every set).
        deepest = qs[int(np.argmin(rho))]
        others = [r for r in regions if r is not region
                  and not (isinstance(r, MeasureRegion) and r.rho(deepest) < 1.0)]
        assert all(float(np.min(r.rho_of_states(qs))) >= OTHER_CLEARANCE - 1e-6
                   for r in others)
        if case.scenario == "start_inside":
            # q_d stays outside the region, from rho 1.2 (where it starts) to 2 and back.
            assert rho[0] == pytest.approx(NEAR_RHO, abs=1e-3)
            assert float(np.min(rho)) >= NEAR_RHO - 1e-3
            assert float(np.max(rho)) == pytest.approx(FAR_RHO, abs=1e-2)
        else:
            # It starts two radii out and goes into the region, on the set where the limits
            # allow (the exoskeleton's q2 = π lies on its limit: as close as its margin).
            assert rho[0] == pytest.approx(FAR_RHO, abs=1e-2)
            assert float(np.min(rho)) < 1.0
            assert case.scenario != "approach" or int(np.argmin(rho)) == 100  # at T/2


@pytest.mark.parametrize("which", ["exo", "ur5"])
def test_a_start_inside_a_region_really_is_inside(which, request) -> None:
    from elregion.regions import make_regions
    from elregion.zoo.singular import START_RHO

    robot, report = request.getfixturevalue(which)
    regions = make_regions(robot, report, b_external=math.pi / 12, b_internal=math.pi / 12)
    starts = [c for c in _cases(robot, report) if c.scenario == "start_inside" and not c.skipped]
    assert starts
    for case in starts:
        q0 = robot.check_configuration(case.overrides["q0"], "q0")  # within the limits
        s = next(s for s in report.sets if f"{s.kind}: {s.describe()}" == case.set)
        region = next(r for r in regions if any(m is s for m in r.sets))
        assert region.inside(q0) and region.rho(q0) == pytest.approx(case.start_rho)
        assert case.start_rho <= START_RHO + 1e-6 or case.start_rho < 1.0


def test_a_set_beyond_the_limits_is_listed_not_run(tmp_path) -> None:
    from elregion import Robot
    from tests.conftest import planar_urdf

    path = tmp_path / "arm.urdf"
    path.write_text(planar_urdf([0.4, 0.3], limit=2.9))  # q2 = π lies 0.24 rad beyond a stop
    robot, report = _robot_and_report(Robot.from_urdf(path))
    cases = _cases(robot, report)
    by_set = {(c.set, c.scenario): c for c in cases}
    far = [c for c in cases if "π" in c.set]
    assert far and all(c.skipped and "joint limits" in c.skipped and not c.overrides
                       for c in far)
    assert not by_set[("external: j2 = 0", "approach")].skipped
    assert not by_set[("external: j2 = 0", "start_inside")].skipped


def test_references_of_a_heavy_arm_are_holdable_or_listed(tmp_path) -> None:
    from elregion import Robot
    from elregion.simulation.build import GRAVITY_SHARE
    from tests.conftest import planar_urdf

    path = tmp_path / "heavy.urdf"  # a vertical 2R arm that 50 N·m drives cannot hold level
    path.write_text(planar_urdf([0.5, 0.5], masses=[6.0, 6.0], axis="0 1 0"))
    robot, report = _robot_and_report(Robot.from_urdf(path))
    assert GRAVITY_SHARE * 50.0 < float(np.max(np.abs(robot.gravity(np.zeros(2)))))
    run = [c for c in _cases(robot, report) if not c.skipped]
    assert run
    for case in run:
        _, traj = _reference(robot, case)
        qs = traj(np.linspace(0.0, 5.0, 101))[0]
        if "q0" in case.overrides:
            qs = np.vstack([qs, case.overrides["q0"]])
        assert np.max(np.abs([robot.gravity(q) for q in qs])) <= GRAVITY_SHARE * 50.0 + 1e-9


def test_the_home_case_starts_at_the_srdf_posture(ur5) -> None:
    from elregion.zoo.families import has_home_posture

    assert has_home_posture("kinova") and has_home_posture("panda")
    assert not has_home_posture("ur5") and not has_home_posture("exo2dof")  # no SRDF posture
    robot, report = ur5  # the case itself needs only the robot's q_home
    assert _cases(robot, report)[-1].scenario != "home"
    home = _cases(robot, report, home=True)[-1]
    assert home.scenario == "home" and home.overrides == {"q0": list(robot.q_home)}
    # UR5's zero posture is singular twice: the elbow and the wrist.
    assert home.start_rho == 0.0 and "elbow_joint = 0" in home.set and "wrist_2" in home.set


def test_stress_cases_are_sized_by_the_robots_own_data(monkeypatch) -> None:
    from elregion import Robot
    from elregion.scenario.config import load_scenario
    from elregion.zoo import stress

    sc, _ = load_scenario("generic")
    robot = Robot.from_name("exo2dof")
    cases = {c.scenario: c for c in stress.stress_cases(robot, sc)}
    assert list(cases) == ["mass_-50", "mass_-20", "mass_+50", "payload", "delay_1",
                           "delay_2", "delay_3", "noise_x5", "pulse"]
    assert cases["mass_-50"].overrides == {"mass_error": -0.5}
    assert cases["delay_3"].overrides == {"plant.delay": 3}
    assert cases["noise_x5"].overrides == {"plant.noise_q": pytest.approx(5e-4),
                                           "plant.noise_dq": pytest.approx(5e-3)}
    assert cases["pulse"].overrides == {"plant.tau_ext": [8.0, 8.0],  # 20 % of 40 N·m
                                        "plant.tau_ext_window": [12.0, 12.2]}  # 60 % of 20 s
    payload = cases["payload"]
    assert payload.overrides["plant.engine"] == "mujoco"
    assert payload.overrides["plant.payload"] == pytest.approx(0.2 * stress.moving_mass(robot),
                                                               abs=1e-3)
    assert bool(payload.skipped) != stress.has_payload_key()
    monkeypatch.setattr(stress, "has_payload_key", lambda: True)
    assert not {c.scenario: c for c in stress.stress_cases(robot, sc)}["payload"].skipped
    assert all(not c.skipped and not c.set for k, c in cases.items() if k != "payload")


# ----------------------------------------------------------------------------- a family's rows
def _family_sweep():
    from elregion.scenario.config import apply_overrides, load_scenario
    from elregion.zoo.cases import CaseRun, ZooCase, case_sweep

    sc, _ = load_scenario("generic")
    sc = apply_overrides(sc, {"duration": 1.0})
    near = ZooCase("exo2dof", "singular", "approach", "external: q2 = 0",
                   {"trajectory.center": [0.0, 0.26], "trajectory.amplitude": [0.0, -0.26],
                    "trajectory.frequency": 0.2, "trajectory.phase": -math.pi / 2},
                   reference_min_rho=0.0)
    late = ZooCase("exo2dof", "stress", "delay_2", overrides={"plant.delay": 2})
    runs = [CaseRun(near, "afrbc", {"controller": "afrbc"}),
            CaseRun(near, "region_nominal", {"controller": "region", "regions.beta": 0.3,
                                             "regions.eta": 0.3, "task_space.k_p": 5.0,
                                             "task_space.k_x": 1.0}),
            CaseRun(late, "dls", {"controller": "dls"})]
    return case_sweep(sc, runs)


def test_a_family_is_a_sweep_of_labelled_runs() -> None:
    from elregion.sweep.engine import _plan
    from elregion.sweep.rows import columns
    from elregion.zoo.cases import LABELS

    d = _family_sweep()
    assert d.n_runs == 3 and [p.name for p in d.grid] == list(LABELS)
    cols = columns(d)
    assert cols[2:2 + len(LABELS)] == list(LABELS)
    assert {"min_singularity_measure", "time_in_singular_region_s", "tracking"} <= set(cols)
    point = d.points[1]
    assert (point["family"], point["scenario"], point["set"], point["controller"]) == \
        ("singular", "approach", "external: q2 = 0", "region_nominal")
    assert json.loads(point["overrides"])["controller"] == "region"
    # The labels set nothing; each run's own keys do.
    specs = [spec for _, spec in _plan(d, {})]
    assert [s.scenario["controller"] for s in specs] == ["afrbc", "region", "dls"]
    assert specs[0].scenario["trajectory"]["center"] == [0.0, 0.26]
    assert specs[1].scenario["regions"]["beta"] == 0.3
    assert specs[2].scenario["plant"]["delay"] == 2
    assert all(s.scenario["duration"] == 1.0 and s.scenario["robot"] == "exo2dof"
               for s in specs)
    other = _family_sweep()
    assert other.fingerprint() == d.fingerprint()


def test_a_controllers_own_keys_reach_its_runs_only() -> None:
    from elregion.zoo.cases import ZooCase
    from elregion.zoo.command import split_settings
    from elregion.zoo.families import family_runs

    shared, own = split_settings(["task_space.tune_kp=false", "afrbc:afrbc.gamma_inertia=600",
                                  "region_nominal:K2=20:10", "afrbc:plant.delay=1"])
    assert shared == {"task_space.tune_kp": False}
    assert own == {"afrbc": {"afrbc.gamma_inertia": 600.0, "plant.delay": 1},
                   "region_nominal": {"afrbc.K2": (20.0, 10.0)}}
    late = ZooCase("exo2dof", "stress", "delay_2", overrides={"plant.delay": 2})
    tuned = {"exo2dof": {"overrides": {"regions.beta": 0.3, "task_space.k_p": 5.0}}}
    runs, missing = family_runs([late], ["afrbc", "region_nominal", "dls"], tuned, own)
    assert not missing
    keys = {r.controller: r.scenario_overrides() for r in runs}
    # A controller's own key wins over the case's (afrbc's delay 1 over the case's 2).
    assert keys["afrbc"]["afrbc.gamma_inertia"] == 600.0 and keys["afrbc"]["plant.delay"] == 1
    assert keys["region_nominal"]["afrbc.K2"] == (20.0, 10.0)
    assert keys["region_nominal"]["task_space.k_p"] == 5.0
    assert keys["region_nominal"]["plant.delay"] == 2
    assert "afrbc.gamma_inertia" not in keys["dls"] and keys["dls"]["plant.delay"] == 2
    with pytest.raises(InvalidParameter, match="controller's name"):
        split_settings([":afrbc.gamma=1"])
    with pytest.raises(InvalidParameter, match="other than controller"):
        split_settings(["afrbc:controller=dls"])


def test_a_family_csv_holds_its_labels_and_resumes(tmp_path) -> None:
    from elregion.simulation.metrics import METRICS
    from elregion.sweep.csvio import read_sweep_csv, write_sweep_csv

    d = _family_sweep()
    rows = [{"point": i, "sample": 0, **p, "seed": 0, "q0_rad": [0.0, 0.5],
             **{k: (False if k == "diverged" else 1 if k == "region_entries" else 0.25)
                for k in METRICS}, "diverged_at_s": None, "run_time_s": 0.1, "status": "ok",
             "tracking": "ok", "tracking_reason": "", "error": ""}
            for i, p in enumerate(d.points)]
    out = tmp_path / "family.csv"
    write_sweep_csv(out, d, rows)
    with open(out, newline="") as fh:
        read = list(csv.DictReader(fh))
    assert [(r["family"], r["scenario"], r["set"], r["controller"]) for r in read] == [
        ("singular", "approach", "external: q2 = 0", "afrbc"),
        ("singular", "approach", "external: q2 = 0", "region_nominal"),
        ("stress", "delay_2", "", "dls")]
    assert read[0]["reference_min_rho"] == "0.0" and read[2]["reference_min_rho"] == ""
    assert read[0]["min_singularity_measure"] == "0.25"
    assert read[0]["time_in_singular_region_s"] == "0.25"
    assert sorted(read_sweep_csv(out, d)) == [0, 1, 2]  # every row is kept on a resume


def _family_row(controller, scenario="approach", family="singular", status="ok", **metrics):
    base = {"task_rmse_m": 0.004, "effort_minus_gravity_window_nm2s": 1.0,
            "torque_rate_nm_s": 10.0}
    return {"robot": "exo2dof", "family": family, "scenario": scenario, "set": "s",
            "controller": controller, "status": status, **base, **metrics}


def test_afrbc_is_as_good_only_on_rmse_and_effort_both() -> None:
    from elregion.zoo.compare import duels, losses, summarize

    rows = [
        _family_row("afrbc", "a"), _family_row("region_nominal", "a", task_rmse_m=0.005),
        _family_row("afrbc", "b", torque_rate_nm_s=20.0),
        _family_row("region_nominal", "b", effort_minus_gravity_window_nm2s=0.5),
        _family_row("afrbc", "c"), _family_row("region_nominal", "c", status="diverged"),
        _family_row("afrbc", "d", status="failed"), _family_row("region_nominal", "d"),
        _family_row("afrbc", "e", family="stress"),  # no baseline row: not a case
        _family_row("dls", "a"),
    ]
    found = duels(rows)
    assert [d.scenario for d in found] == ["a", "b", "c", "d"]
    assert [d.as_good for d in found] == [True, False, True, False]
    assert [d.smoother for d in found] == [False, False, True, False]
    summary = summarize(found)
    assert summary["overall"]["cases"] == 4 and summary["overall"]["as_good"] == 2
    assert summary["overall"]["as_good_share"] == 0.5 and not summary["goal_met"]
    assert summary["families"]["singular"]["scenarios"]["b"]["effort_no_more"] == 0
    assert summary["overall"]["unfinished_a"] == 1 and summary["overall"]["unfinished_b"] == 1
    assert [d.scenario for d in losses(found)] == ["b", "d"]
    good = summarize(duels([_family_row("afrbc", "a", torque_rate_nm_s=5.0),
                            _family_row("region_nominal", "a")]))
    assert good["goal_met"] and good["overall"]["median_rate_ratio"] == 0.5


def test_the_family_report_rows_carry_labels_status_and_where_the_arm_went() -> None:
    from elregion.zoo.cases import ZooCase
    from elregion.zoo.family_report import make_family_report

    d = _family_sweep()
    metrics = {"task_rmse_m": 0.05, "effort_minus_gravity_window_nm2s": 1.0,
               "torque_rate_nm_s": 10.0, "min_singularity_measure": 1e-4,
               "time_in_singular_region_s": 0.4, "max_torque_ratio": 0.5}
    rows = [{"point": 0, "sample": 0, "status": "ok", "error": "", **metrics},
            {"point": 1, "sample": 0, "status": "ok", "error": "",
             **{**metrics, "task_rmse_m": 0.002}}]
    skipped = ZooCase("exo2dof", "stress", "payload", skipped="no plant.payload key")
    report = make_family_report(
        ("singular", "stress"), ("afrbc", "region_nominal", "dls"), 1.0,
        RobotListing((RobotInfo("exo2dof", 2, "position", 2, (40.0, 40.0)),)),
        [*(r.case for r in d.runs), skipped], rows, d,
        {"exo2dof": {"sets": 2, "external": 1, "internal": 1, "described": [], "error": ""}},
        {"exo2dof": {"overrides": {"regions.beta": 0.3}}})
    data = json.loads(json.dumps(report.to_json(), allow_nan=False))
    first = data["rows"][0]
    assert (first["family"], first["scenario"], first["set"]) == \
        ("singular", "approach", "external: q2 = 0")
    assert first["min_singularity_measure"] == 1e-4
    assert first["time_in_singular_region_s"] == 0.4
    assert first["status"] == "failed_to_track" and "50 mm" in first["reason"]
    assert first["overrides"]["trajectory.center"] == [0.0, 0.26]
    assert data["rows"][1]["status"] == "ok"
    assert data["rows"][2]["status"] == NOT_RUN
    assert data["skipped"][0]["scenario"] == "payload"
    assert data["robots"][0]["nominal_setting"] == {"overrides": {"regions.beta": 0.3}}
    comp = data["comparison"]
    assert comp["overall"]["cases"] == 1 and comp["overall"]["as_good"] == 0
    assert comp["losses"][0]["rmse_a"] == 0.05
    assert data["counts"]["singular"]["afrbc"]["failed_to_track"] == 1
    text = report.text()
    assert "afrbc against region_nominal" in text and "goal met: no" in text
    assert "exo2dof · payload: no plant.payload key" in text


@pytest.mark.parametrize(("family", "word"), [
    ("bogus", "one of tracking"), ("tracking,singular", "tracking alone"), (",", "one of")])
def test_bad_families_are_refused(family, word) -> None:
    from elregion.zoo.families import parse_families

    with pytest.raises(InvalidParameter, match=word):
        parse_families(family)
    assert parse_families("stress, singular,stress") == ("stress", "singular")


@pytest.mark.parametrize("argv", [
    ["zoo", "--family", "bogus"],
    ["zoo", "--family", "singular", "--controllers", "nosuch"],
    ["zoo", "--family", "singular", "--robots", "nosuch"],
    ["zoo", "--controllers", "afrbc,region_nominal"],  # tracking: region_tuned is its baseline
    ["zoo", "--family", "stress", "--set", "nosuch:afrbc.gamma=1"],  # not among --controllers
    ["zoo", "--family", "stress", "--set", "afrbc:afrbc.gamma=-1"],  # refused before any run
    ["zoo", "--family", "stress", "--set", "afrbc:nosuch=1"],
    ["zoo", "--set", "afrbc:afrbc.gamma=1"],  # the tracking family has no own keys
])
def test_cli_bad_family_input_is_one_line_and_exit_2(argv, capsys) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err


@pytest.mark.slow
def test_the_singular_family_runs_on_two_small_arms_end_to_end(tmp_path, capsys) -> None:
    from elregion.zoo.command import run_case_zoo

    out, js = tmp_path / "singular.csv", tmp_path / "singular.json"
    argv = ["zoo", "--family", "singular", "--robots", "exo2dof,asr_twodof", "--controllers",
            "afrbc,dls", "--duration", "2", "--workers", "1", "--out", str(out),
            "--json", str(js)]
    assert main(argv) == 0
    assert "family singular · 2 robots · 16 runs" in capsys.readouterr().out
    data = json.loads(js.read_text())
    rows = data["rows"]
    # Two sets each, two cases per set, two controllers; no home posture in either.
    assert len(rows) == 16 and not data["skipped"]
    assert {r["scenario"] for r in rows} == {"approach", "start_inside"}
    for r in rows:
        assert r["family"] == "singular" and r["set"]
        assert r["status"] in ("ok", "failed_to_track", "saturated", "chattering", "diverged")
        assert r["min_singularity_measure"] is not None
        assert r["time_in_singular_region_s"] is not None
    dls = [r for r in rows if r["controller"] == "dls"]
    assert all(r["time_in_singular_region_s"] > 0 for r in dls)  # the arm got there
    with open(out, newline="") as fh:
        assert len(list(csv.DictReader(fh))) == 16
    again = run_case_zoo("singular", ["exo2dof", "asr_twodof"], ["afrbc", "dls"],
                         duration_s=2.0, out=out, workers=1)
    assert again.sweep.ran == [] and len(again.sweep.kept) == 16
    assert again.report.to_json()["rows"] == rows


@pytest.mark.slow
def test_baxters_start_on_its_coupled_set_commands_within_its_limits(tmp_path) -> None:
    # The singular family's one AFRBC case with a command over a limit in a transient (1.08×,
    # gravity needing 0.72×): the learned residual had wound up past the limit, and the guard
    # scaled around it. It now holds Ĝ on that joint and keeps the command within the limits.
    from elregion.zoo.command import run_case_zoo

    zoo = run_case_zoo("singular", ["baxter"], ["afrbc"], duration_s=10.0, workers=1)
    rows = [r for r in zoo.report.to_json()["rows"] if r["scenario"] == "start_inside"
            and r["set"].startswith("external")]
    assert len(rows) == 1
    row = rows[0]
    assert row["max_torque_ratio"] <= 1.0 + 1e-12
    assert row["status"] == "ok", row["reason"]
    assert row["time_in_singular_region_s"] > 0  # it did start inside
