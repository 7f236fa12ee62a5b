"""From a simulation to its HTML animation: the singular regions drawn in task space.

A joint-space region {ρ < 1} maps to a band of tool distances from the base: sample
configurations inside it, take the smallest and largest distance. For a planar robot the band is
an annulus in the plane of motion (the exoskeleton's outer band r(b_E) … l1 + l2 and inner band
|l1 − l2| … r(π − b_I)); for a 3-D robot a spherical shell. Regions whose image spreads over most
of the workspace (a wrist singularity happens anywhere) are not drawn.
"""

from __future__ import annotations

import os

import numpy as np

from elregion.sim import Setup, SimulationResult
from elregion.singularity import JointRegion

__all__ = ["export_result_html", "region_shapes"]

_COLORS = {"external": 0xD62728, "internal": 0x17BECF}


def _base_point(robot) -> np.ndarray:
    import pinocchio as pin

    pin.forwardKinematics(robot.model, robot.data, robot.q_home)
    return robot.data.oMi[1].translation.copy()


def region_shapes(setup: Setup, samples: int = 600, seed: int = 0) -> list:
    """Task-space drawings of the setup's singular regions (see the module docstring)."""
    from elregion.viz.meshcat_html import RegionShape

    robot = setup.robot
    rng = np.random.default_rng(seed)
    base = _base_point(robot)
    axes = robot.task.selection[robot.task.position_rows, :3]
    normal = np.cross(axes[0], axes[1]) if len(axes) == 2 else None
    reach_pts = rng.uniform(robot.sample_lower, robot.sample_upper, size=(200, robot.n))
    reach = max(float(np.linalg.norm(robot.frame_pose(q)[0] - base)) for q in reach_pts)
    shapes = []
    for region in setup.regions:
        pts = rng.uniform(robot.sample_lower, robot.sample_upper, size=(samples, robot.n))
        if isinstance(region, JointRegion):
            j = region.joint
            pts[:, j] = region.value + rng.uniform(-region.radius, region.radius, size=samples)
            inside = pts
        else:
            members = getattr(region, "sets", (region.singular_set,))
            points = np.concatenate([m.points for m in members if len(m.points)] or [pts])
            near = points[rng.integers(0, len(points), size=samples)]
            inside = near + rng.normal(scale=region.radius / 3, size=near.shape)
            inside = inside[[region.rho(q) < 1.0 for q in inside]]
        if len(inside) < 10:
            continue
        d = np.array([np.linalg.norm(robot.frame_pose(q)[0] - base) for q in inside])
        r_in, r_out = float(d.min()), float(d.max())
        if r_out - r_in > 0.5 * reach or r_out - r_in < 1e-6:
            continue
        shapes.append(RegionShape(
            center=tuple(base), normal=None if normal is None else tuple(normal),
            r_inner=max(r_in, 0.0), r_outer=r_out, color=_COLORS[region.kind], opacity=0.22,
            label=f"{region.kind} region {region.singular_set.describe()}",
        ))
    return shapes


def export_result_html(setup: Setup, result: SimulationResult, path: str | os.PathLike[str],
                       *, fps: float = 30.0) -> None:
    """Write the Meshcat HTML animation of ``result`` (robot, tool paths, singular regions)."""
    from elregion.viz.meshcat_html import export_html

    export_html(
        setup.robot, result.t, result.q, path,
        tool_path=result.p, desired_path=result.p_d, regions=region_shapes(setup), fps=fps,
        title=f"elregion · {result.robot} · {result.controller} · preset {result.preset}",
    )
