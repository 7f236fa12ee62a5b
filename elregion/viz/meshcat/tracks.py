"""The robot's motion as the animation holds it: one pose track per moving link, and its extent.

The animation carries transforms only, never geometry per frame (Drake #23206): one scene node
per moving link gets a position and a quaternion track sampled at the frame rate, and the link's
visuals are static children of that node.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from elregion.viz.meshcat.geometry import circle, thin
from elregion.viz.meshcat.regions import RegionShape, RegionTrace

__all__ = ["LinkTrack", "content_spheres", "frame_keys", "link_names", "link_tracks",
           "node_name"]


@dataclass(frozen=True)
class LinkTrack:
    """World poses of one moving link (its joint frame) at the frame times.

    Attributes:
        joint_id: Pinocchio id of the joint that moves the link.
        name: Scene node name of the link.
        positions: Positions [m], shape (F, 3).
        quaternions: Orientations (x, y, z, w) as three.js wants them, shape (F, 4),
            sign-continuous from frame to frame.
    """

    joint_id: int
    name: str
    positions: np.ndarray
    quaternions: np.ndarray


def frame_keys(t: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Animation keys [frames] (F,) and their times [s] (F,) for samples ``t`` [s] (k,).

    One key per frame from the first sample on; the last key is the last sample, even between
    two frames.
    """
    span = (t[-1] - t[0]) * fps
    keys = np.arange(math.floor(span + 1e-9) + 1, dtype=float)
    if span - keys[-1] > 1e-6:
        keys = np.append(keys, span)
    return keys, t[0] + keys / fps


def node_name(name: str) -> str:
    """``name`` as one scene-path element: meshcat splits paths at '/'."""
    return re.sub(r"[/\s]+", "_", name) or "_"


def link_names(model: pin.Model) -> dict[int, str]:
    """Scene node name per joint id: the link the joint moves (its first body frame)."""
    names: dict[int, str] = {}
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint not in names:
            names[frame.parentJoint] = node_name(frame.name)
    for j in range(model.njoints):
        names.setdefault(j, node_name(model.names[j]))
    return names


def link_tracks(
    model: pin.Model, geom_model: pin.GeometryModel, q_frames: np.ndarray
) -> list[LinkTrack]:
    """The pose tracks of the links that carry a visual and move.

    Args:
        model: The robot's kinematic model.
        geom_model: Its visual model.
        q_frames: Joint positions at the frame times, shape (F, model.nq).

    Returns:
        One track per moving joint with a visual, in joint order.
    """
    joints = sorted({g.parentJoint for g in geom_model.geometryObjects if g.parentJoint > 0})
    names = link_names(model)
    data = model.createData()
    n_frames = q_frames.shape[0]
    pos = np.zeros((len(joints), n_frames, 3))
    quat = np.zeros((len(joints), n_frames, 4))
    for f, qf in enumerate(q_frames):
        pin.forwardKinematics(model, data, qf)
        for i, j in enumerate(joints):
            placement = data.oMi[j]
            pos[i, f] = placement.translation
            quat[i, f] = pin.Quaternion(placement.rotation).coeffs()  # (x, y, z, w)
    # q and -q are one rotation; keep neighbours on the same side so interpolation is short.
    for i in range(len(joints)):
        flips = np.einsum("fk,fk->f", quat[i, 1:], quat[i, :-1]) < 0
        sign = np.concatenate([[1.0], np.cumprod(np.where(flips, -1.0, 1.0))])
        quat[i] *= sign[:, None]
    return [LinkTrack(j, names[j], pos[i], quat[i]) for i, j in enumerate(joints)]


def _local_aabb_sphere(geom: pin.GeometryObject) -> tuple[np.ndarray, float] | None:
    """Centre (3,) and radius [m] of a sphere around a geometry, in the geometry's frame."""
    try:  # Pinocchio's meshes are loaded with their URDF scale applied
        shape = geom.geometry
        shape.computeLocalAABB()
        return np.asarray(shape.aabb_center, dtype=float), float(shape.aabb_radius)
    except (AttributeError, RuntimeError):
        return None


def content_spheres(
    model: pin.Model,
    geom_model: pin.GeometryModel,
    q_frames: np.ndarray,
    actual: np.ndarray | None,
    desired: np.ndarray | None,
    regions: list[RegionShape | RegionTrace],
) -> list[tuple[np.ndarray, float]]:
    """Spheres (centre [m] (3,), radius [m]) that enclose everything drawn over the run.

    The robot is sampled at 60 of the frames ``q_frames`` (F, model.nq), the paths (m, 3) [m]
    at 400 points each.
    """
    spheres: list[tuple[np.ndarray, float]] = []
    data = model.createData()
    geom_data = geom_model.createData()
    local = [_local_aabb_sphere(g) for g in geom_model.geometryObjects]
    picks = np.unique(np.linspace(0, q_frames.shape[0] - 1, 60).round().astype(int))
    for f in picks:
        pin.forwardKinematics(model, data, q_frames[f])
        pin.updateGeometryPlacements(model, data, geom_model, geom_data)
        for g, sphere in enumerate(local):
            if sphere is not None:
                spheres.append((geom_data.oMg[g].act(sphere[0]), sphere[1]))
        spheres.extend((data.oMi[j].translation.copy(), 0.0) for j in range(model.njoints))
    for path in (actual, desired):
        if path is not None:
            spheres.extend((p, 0.0) for p in thin(path, 400))
    for region in regions:
        if isinstance(region, RegionTrace):
            spheres.extend((p, region.radius) for path in region.paths for p in thin(path, 400))
            spheres.extend((p, 2 * region.radius) for p in region.marks)
            continue
        c = np.array(region.center)
        if region.normal is None:
            spheres.append((c, region.r_outer))
        else:
            ring = circle(c, np.array(region.normal), region.r_outer, 32)
            spheres.extend((p, 0.0) for p in ring)
    return spheres
