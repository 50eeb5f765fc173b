"""From joint values to a full qpos: default pose, couplings, base resting on the floor."""

from __future__ import annotations

import attrs
import mujoco
import numpy as np

from crisp.analysis import default_qpos, keyframe_index
from crisp.profile import RobotProfile


def _joint_adr(model: mujoco.MjModel, name: str) -> int:
    return int(model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)])


def _free_adr(model: mujoco.MjModel, body: str) -> int:
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
        if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE):
            return int(model.jnt_qposadr[j])
    return -1


def base_qpos(model: mujoco.MjModel, profile: RobotProfile) -> np.ndarray:
    """qpos of the default pose before any joint value is applied (keyframe or qpos0)."""
    key = keyframe_index(model, profile.keyframe or None)
    qpos = default_qpos(model, key)
    if profile.floating_base and profile.base_pose:
        adr = _free_adr(model, profile.base_body)
        qpos[adr:adr + 7] = profile.base_pose
        quat = qpos[adr + 3:adr + 7]
        norm = float(np.linalg.norm(quat))
        qpos[adr + 3:adr + 7] = quat / norm if norm > 0 else (1.0, 0.0, 0.0, 0.0)
    return qpos


def posed_qpos(
    model: mujoco.MjModel, profile: RobotProfile, values: dict[str, float]
) -> np.ndarray:
    """qpos with every joint of J at its default or at ``values``, followers coupled."""
    qpos = base_qpos(model, profile)
    current: dict[str, float] = {}
    for joint in profile.joints:
        value = joint.clip(values.get(joint.name, joint.default))
        current[joint.name] = value
        qpos[_joint_adr(model, joint.name)] = value
    for f in profile.followers:
        if f.leader in current:
            qpos[_joint_adr(model, f.name)] = f.offset + f.ratio * current[f.leader]
    return qpos


def _robot_geoms(model: mujoco.MjModel, root_body: str) -> list[int]:
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, root_body)
    return [
        g for g in range(model.ngeom)
        if int(model.body_rootid[model.geom_bodyid[g]]) == root
        and int(model.geom_type[g]) != int(mujoco.mjtGeom.mjGEOM_PLANE)
    ]


_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)


def geom_points(model: mujoco.MjModel, data: mujoco.MjData, g: int, exact: bool = False) -> np.ndarray:
    """World points bounding geom ``g``: the 8 corners of its local bounding box, or with
    ``exact`` a mesh's own vertices (G1 has 390k faces: corners are what camera fitting needs)."""
    xmat = data.geom_xmat[g].reshape(3, 3)
    if exact and int(model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_MESH):
        m = int(model.geom_dataid[g])
        start, count = model.mesh_vertadr[m], model.mesh_vertnum[m]
        local = model.mesh_vert[start:start + count]
    else:
        center, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        local = center + _CORNERS * half
    return data.geom_xpos[g] + local @ xmat.T


def robot_points(model: mujoco.MjModel, data: mujoco.MjData, root_body: str,
                 exact: bool = False) -> np.ndarray:
    """Bounding points of all the robot's geoms, after mj_kinematics (see geom_points)."""
    pts = [geom_points(model, data, g, exact) for g in _robot_geoms(model, root_body)]
    return np.concatenate(pts) if pts else np.zeros((0, 3))


def floor_height(model: mujoco.MjModel) -> float | None:
    """Height of the highest upward-facing plane fixed to the world, or None.

    The plane may sit on the world body or on a static child body (the duck's scene puts
    its floor in ``<body name="floor">``), so its world pose is read after kinematics.
    """
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    heights = []
    for g in range(model.ngeom):
        if (int(model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_PLANE)
                and model.body_weldid[model.geom_bodyid[g]] == 0
                and data.geom_xmat[g, 8] > 0.99):  # plane normal (local z) points up
            heights.append(float(data.geom_xpos[g, 2]))
    return max(heights) if heights else None


def settle_on_floor(model: mujoco.MjModel, profile: RobotProfile) -> RobotProfile:
    """A floating base moved vertically so that the robot's lowest point rests on the floor.

    TIAGo's scene puts its floor at z = -0.99 while the base sits at 0: at qpos0 it hovers.
    """
    floor = floor_height(model)
    if not profile.floating_base or not profile.base_pose or floor is None:
        return profile
    data = mujoco.MjData(model)
    data.qpos[:] = posed_qpos(model, profile, {})
    mujoco.mj_kinematics(model, data)
    pts = robot_points(model, data, profile.base_body, exact=True)
    if len(pts) == 0:
        return profile
    gap = float(pts[:, 2].min()) - floor
    if abs(gap) < 1e-3:
        return profile
    pose = list(profile.base_pose)
    pose[2] -= gap
    note = f"floating base moved {-gap:+.3f} m in z to rest on the floor"
    return attrs.evolve(profile, base_pose=tuple(pose), warnings=profile.warnings + (note,))
