"""Regions the reference passes through: the push of a set that does not bound the workspace from
outside (an interior set, or an inner boundary) yields while q_d is in it."""

from __future__ import annotations

import numpy as np
import pytest

from elregion.regions import JointRegion, make_regions
from elregion.scenario.params import RegionParams
from tests.reference.push import RegionPushes, pass_weight


def test_pass_weight_is_a_smooth_step_of_the_references_distance() -> None:
    assert pass_weight(0.3, 0.5) == 0.0 and pass_weight(1.0, 0.5) == 0.0
    assert pass_weight(1.5, 0.5) == 1.0 and pass_weight(4.0, 0.5) == 1.0
    rho = np.linspace(1.0, 1.5, 101)
    w = np.array([pass_weight(r, 0.5) for r in rho])
    assert np.all(np.diff(w) >= 0) and w[50] == pytest.approx(0.5)
    assert np.max(np.abs(np.diff(w))) < 0.02  # no jump


@pytest.fixture(scope="module")
def ur5_regions(ur5, report_of):
    regions = make_regions(ur5, report_of(ur5), b_external=0.26, b_internal=0.26)
    wrist = next(r for r in regions if isinstance(r, JointRegion)
                 and ur5.joint_names[r.joint] == "wrist_2_joint" and abs(r.value) < 1e-6)
    elbow = next(r for r in regions if isinstance(r, JointRegion)
                 and ur5.joint_names[r.joint] == "elbow_joint" and abs(r.value) < 1e-6)
    return ur5, wrist, elbow


def test_every_set_but_the_outer_boundary_is_passable(ur5_regions, ur5, report_of) -> None:
    ur5, wrist, elbow = ur5_regions
    regions = make_regions(ur5, report_of(ur5), b_external=0.26, b_internal=0.26)
    folded = next(r for r in regions if isinstance(r, JointRegion)
                  and ur5.joint_names[r.joint] == "elbow_joint" and abs(r.value) > 3.0)
    assert [s.boundary for s in folded.sets] == ["inner"]
    # wrist_2 = 0 bounds no workspace, the folded elbow bounds it from inside, the stretched
    # elbow (elbow = 0) from outside: only there does the reference ask for what no arm has.
    pushes = RegionPushes([wrist, folded, elbow], RegionParams(), ur5.n)
    assert pushes.passable == [True, True, False]
    interior = RegionPushes([wrist, folded, elbow], RegionParams(pass_through="interior"), ur5.n)
    assert interior.passable == [True, False, False]
    assert RegionPushes([wrist], RegionParams(pass_through="none"), ur5.n).passable == [False]
    # The core reads the same from the regions' specs.
    assert [(r.spec()["interior"], r.spec()["inside"]) for r in (wrist, folded, elbow)] == \
        [(True, True), (False, True), (False, False)]


def test_the_push_yields_while_the_reference_is_inside_and_returns_after(ur5_regions) -> None:
    ur5, wrist, elbow = ur5_regions
    j = wrist.joint
    q = np.array([0.0, -1.2, 1.3, -1.5, 0.05, 0.0])  # inside the wrist region
    pushes = RegionPushes([wrist], RegionParams(tuning="off"), ur5.n)
    args = (q, np.zeros(ur5.n), 0.0, np.full(1, np.nan), np.zeros((1, ur5.n)))
    alone = pushes(*args)
    assert alone.push[j] != 0.0 and alone.weight[0] == 1.0
    q_in, q_far, q_mid = q.copy(), q.copy(), q.copy()
    q_in[j], q_far[j], q_mid[j] = -0.02, 0.6, 1.25 * wrist.radius
    inside = pushes(*args, q_d=q_in)
    assert not inside.push.any() and inside.weight[0] == 0.0 and not inside.side.any()
    far = pushes(*args, q_d=q_far)
    np.testing.assert_array_equal(far.push, alone.push)
    mid = pushes(*args, q_d=q_mid)  # ρ(q_d) = 1.25: half of it
    assert mid.weight[0] == pytest.approx(0.5)
    np.testing.assert_allclose(mid.push, 0.5 * alone.push, rtol=1e-12)
    # The boundary set never yields: the reference asking for it is what the push is for.
    q_elbow = q.copy()
    q_elbow[2] = 0.05
    blocked = RegionPushes([elbow], RegionParams(tuning="off"), ur5.n)
    args = (q_elbow, np.zeros(ur5.n), 0.0, np.full(1, np.nan), np.zeros((1, ur5.n)))
    np.testing.assert_array_equal(blocked(*args, q_d=q_elbow).push, blocked(*args).push)


def test_the_ur5_follows_its_reference_into_the_folded_elbow(build) -> None:
    """The singular family's UR5 case `approach · elbow_joint = π` (a folded elbow, the inner
    workspace boundary), cut to 4 s: q_d reaches the set at 2.5 s. Held out of the region, as
    under `interior`, the arm missed the reference by 175 mm at the torque limit, chattering."""
    from elregion.simulation.metrics import run_status
    from tests.conftest import scenario

    case = {"robot": "ur5", "duration": 4.0, "trajectory.kind": "sinusoid",
            "trajectory.center": [-1.2642, -0.61, 2.8548, -0.7247, 0.3789, -0.3889],
            "trajectory.amplitude": [0.0, 0.0, 0.2368, 0.0, 0.0, 0.0],
            "trajectory.frequency": 0.2, "trajectory.phase": -1.5707963267948966}
    from elregion import simulate

    through = build(scenario("generic", **{k.replace(".", "__"): v for k, v in case.items()}))
    m = simulate(through).metrics()
    assert run_status(m).status == "ok" and m["task_rmse_m"] < 0.002
    assert m["time_in_singular_region_s"] > 1.0  # it went in, with the reference
    held = build(scenario("generic", regions__pass_through="interior",
                          **{k.replace(".", "__"): v for k, v in case.items()}))
    assert simulate(held).metrics()["task_rmse_m"] > 0.02


def test_a_set_passed_through_has_no_task_region(build) -> None:
    """The exoskeleton's q2 = π (an inner boundary) has a task-space region (18)–(19) around
    its image only where the reference may not pass through it."""
    from tests.conftest import scenario

    inside = build(scenario(duration=0.1))
    interior = build(scenario(duration=0.1, regions__pass_through="interior"))
    assert [t.boundary for t in inside.task_regions] == ["inner"]  # the geometry: there
    assert inside.controller.task_regions == []  # but the controller pulls from none
    assert [t.boundary for t in interior.task_regions] == ["inner"]
    assert [t.label for t in interior.controller.task_regions] == ["q2 = π"]
