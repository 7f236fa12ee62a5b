"""Singularity measure, discovery, classification and region functions."""

from __future__ import annotations

import numpy as np
import pytest

import elregion
from elregion import Robot
from elregion.singularity import (
    JointRegion,
    MeasureRegion,
    SingularityMeasure,
    find_singular_sets,
    make_regions,
    wrap_angle,
)
from tests.conftest import fd_gradient, planar_urdf

L1, L2 = 0.27, 0.34


# ----------------------------------------------------------------------------- measure
@pytest.mark.parametrize(
    "name, task, kind",
    [
        ("exo2dof", None, "abs_det"),
        ("ur5", "pose", "abs_det"),
        ("ur5", "position", "sigma_min"),
        ("panda", "pose", "sigma_min"),
        ("panda", "position", "sigma_min"),
        ("panda", "position", "manipulability"),
    ],
)
def test_measure_gradient_matches_finite_differences(name, task, kind, rng) -> None:
    robot = Robot.from_name(name, task=task)
    meas = SingularityMeasure(robot, kind)
    for _ in range(4):
        q = rng.uniform(robot.sample_lower, robot.sample_upper)
        s, g = meas.value_and_gradient(q)
        assert s == pytest.approx(meas.value(q), abs=1e-14)
        np.testing.assert_allclose(g, fd_gradient(meas.value, q), atol=1e-5)


def test_exo_measure_is_abs_det(exo: Robot, rng) -> None:
    meas = SingularityMeasure(exo)
    assert meas.kind == "abs_det"
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, size=2)
        assert meas.value(q) == pytest.approx(L1 * L2 * abs(np.sin(q[1])), abs=1e-12)


def test_measure_rejects_bad_kind(exo: Robot) -> None:
    with pytest.raises(elregion.InvalidParameter, match="one of"):
        SingularityMeasure(exo, "condition_number")
    with pytest.raises(elregion.InvalidParameter, match="not square"):
        SingularityMeasure(Robot.from_name("panda"), "abs_det")


# ----------------------------------------------------------------------------- discovery
def test_exo_has_one_external_and_one_internal_set(exo: Robot) -> None:
    report = find_singular_sets(exo)
    assert [s.kind for s in report.sets] == ["external", "internal"]
    ext, intl = report.sets
    assert ext.values == {"q2": 0.0} and ext.joint_names == ("q2",)
    assert intl.values == {"q2": pytest.approx(np.pi)}
    assert ext.boundary == "outer" and intl.boundary == "inner"
    np.testing.assert_allclose(ext.task_point, [L1 + L2, 0.0], atol=1e-9)
    np.testing.assert_allclose(intl.task_point, [L1 - L2, 0.0], atol=1e-9)
    # The internal set's image is the circle of radius |l1 - l2| about the shoulder.
    assert intl.task_region is not None
    np.testing.assert_allclose(intl.task_region.center, [0, 0], atol=2e-3)
    assert intl.task_region.radius == pytest.approx(abs(L1 - L2), abs=2e-3)
    assert ext.task_region is None


def test_report_json_schema(exo: Robot) -> None:
    data = find_singular_sets(exo).to_json()
    assert data["robot"] == "exo2dof" and data["frame"] == "tool"
    assert data["task_axes"] == ["x", "z"] and data["measure"] == "abs_det"
    for entry in data["sets"]:
        assert set(entry) >= {"kind", "joints", "values", "q", "task_point"}
        assert entry["kind"] in ("external", "internal")
        for v in entry["values"].values():
            assert -np.pi < v <= np.pi
    assert "q2 = 0" in find_singular_sets(exo).table()


def test_ur5_pose_sets(ur5: Robot) -> None:
    report = find_singular_sets(ur5)
    kinds = {s.describe(): s.kind for s in report.sets}
    assert kinds["elbow_joint = 0"] == "external"
    assert kinds["wrist_2_joint = 0"] == "internal"
    coupled = [s for s in report.sets if s.values is None]
    assert len(coupled) == 1
    assert set(coupled[0].joint_names) == {"shoulder_lift_joint", "elbow_joint", "wrist_1_joint"}


def test_panda_completes_and_reports_sets(panda: Robot) -> None:
    report = find_singular_sets(panda)
    assert report.sets and report.converged > 0
    assert any(s.kind == "external" for s in report.sets)


@pytest.mark.parametrize("seed", [0, 1])
def test_unseen_2r_with_offsets(write_urdf, seed) -> None:
    # Offsets in the URDF joint origins move the singular angles: q2 = -0.5 and pi - 0.5.
    robot = Robot.from_urdf(write_urdf(planar_urdf([0.4, 0.3], offsets=[0.3, 0.5])))
    report = find_singular_sets(robot, seed=seed)
    assert [(s.kind, s.values) for s in report.sets] == [
        ("external", {"j2": pytest.approx(-0.5, abs=1e-6)}),
        ("internal", {"j2": pytest.approx(np.pi - 0.5, abs=1e-6)}),
    ]


def test_unseen_2r_with_equal_links_has_no_inner_region_point(write_urdf) -> None:
    robot = Robot.from_urdf(write_urdf(planar_urdf([0.3, 0.3])))
    report = find_singular_sets(robot)
    intl = [s for s in report.sets if s.kind == "internal"]
    assert len(intl) == 1 and intl[0].values == {"j2": pytest.approx(np.pi)}
    np.testing.assert_allclose(intl[0].task_point, [0, 0], atol=1e-9)


def test_unseen_redundant_planar_3r(write_urdf) -> None:
    robot = Robot.from_urdf(write_urdf(planar_urdf([0.4, 0.3, 0.2])))
    report = find_singular_sets(robot)
    got = sorted((s.kind, tuple(round(v, 6) for v in s.values.values())) for s in report.sets)
    pi = round(np.pi, 6)
    assert got == sorted(
        [("external", (0.0, 0.0)), ("internal", (0.0, pi)), ("internal", (pi, 0.0)),
         ("internal", (pi, pi))]
    )
    assert all(s.joint_names == ("j2", "j3") for s in report.sets)


def test_discovery_is_reproducible(exo: Robot) -> None:
    a = find_singular_sets(exo, seed=3).to_json()
    b = find_singular_sets(exo, seed=3).to_json()
    assert a == b


def test_wrap_angle() -> None:
    np.testing.assert_allclose(wrap_angle(np.array([-np.pi, np.pi, 3 * np.pi, 0.1])),
                               [np.pi, np.pi, np.pi, 0.1])


# ----------------------------------------------------------------------------- regions
@pytest.fixture(scope="module")
def exo_regions():
    robot = Robot.from_name("exo2dof")
    report = find_singular_sets(robot)
    return robot, report


def test_exo_regions_reduce_to_paper_eq9_eq10(exo_regions, rng) -> None:
    robot, report = exo_regions
    b_e, b_i = np.pi / 12, np.pi / 12
    paper = make_regions(robot, report, b_external=b_e, b_internal=b_i, normalized=False)
    norm = make_regions(robot, report, b_external=b_e, b_internal=b_i)
    assert all(isinstance(r, JointRegion) for r in paper)
    for _ in range(50):
        q = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-0.5, 0.5)])
        d0 = abs(q[1])
        f_e, _ = paper[0].region_function(q)
        assert f_e == pytest.approx(1 / d0**2 - 1 / b_e**2, rel=1e-12)  # eq. (9)
        assert norm[0].region_function(q)[0] == pytest.approx(b_e**2 * f_e, rel=1e-12)
        q_i = np.array([q[0], np.pi - q[1] if q[1] > 0 else -np.pi - q[1]])
        d_pi = abs(wrap_angle(q_i[1] - np.pi))
        assert paper[1].region_function(q_i)[0] == pytest.approx(
            1 / d_pi**2 - 1 / b_i**2, rel=1e-9
        )  # eq. (10)


def test_region_function_sign_and_gradient(exo_regions, rng) -> None:
    robot, report = exo_regions
    regions = make_regions(robot, report, b_external=0.3, b_internal=0.2)
    for region in regions:
        for _ in range(30):
            q = rng.uniform(-np.pi, np.pi, size=2)
            f, g = region.region_function(q)
            rho = region.distance(q)[0]
            assert (f >= 0) == (rho <= 1)
            assert region.inside(q) == (rho < 1)
            if min(abs(q[1]), abs(abs(q[1]) - np.pi)) > 1e-3:  # away from the kink at d = 0
                np.testing.assert_allclose(
                    g, fd_gradient(lambda x, r=region: r.region_function(x)[0], q), rtol=1e-5,
                    atol=1e-6,
                )


def test_measure_region_calibration_and_gradient(ur5: Robot, rng) -> None:
    report = find_singular_sets(ur5)
    regions = make_regions(ur5, report, b_external=0.25, b_internal=0.2)
    coupled = [r for r in regions if isinstance(r, MeasureRegion)]
    assert len(coupled) == 1
    region = coupled[0]
    q0 = region.singular_set.q
    assert region.distance(q0)[0] < 1e-6  # on the set
    s, g = region._deflated(q0)
    probe = q0 + 0.2 * g / np.linalg.norm(g)
    assert region.distance(probe)[0] == pytest.approx(1.0, rel=1e-9)  # rho = 1 at distance b
    for _ in range(5):
        q = q0 + rng.normal(scale=0.1, size=ur5.n)
        np.testing.assert_allclose(
            region.distance(q)[1], fd_gradient(lambda x: region.distance(x)[0], q), rtol=1e-4,
            atol=1e-6,
        )
    # Deflated: the shoulder region does not light up on the elbow set (q3 = 0), where the raw
    # measure |det J| is zero everywhere.
    meas = SingularityMeasure(ur5)
    on_elbow = rng.uniform(-np.pi, np.pi, size=(40, ur5.n))
    on_elbow[:, 2] = 0.0
    raw = np.array([meas.value(q) / region.s_b for q in on_elbow])
    deflated = np.array([region.distance(q)[0] for q in on_elbow])
    assert np.all(raw < 1e-6)
    assert np.mean(deflated > 1.0) > 0.8
    assert "MeasureRegion" in repr(region) and "JointRegion" in repr(regions[0])


def test_region_radius_must_be_positive(exo_regions) -> None:
    robot, report = exo_regions
    with pytest.raises(elregion.InvalidParameter, match="radius"):
        make_regions(robot, report, b_external=0.0, b_internal=0.2)
