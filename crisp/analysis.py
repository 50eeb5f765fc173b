"""Build a RobotProfile from a compiled MuJoCo model (paper §III-A, done deterministically).

Everything here reads the MjModel; nothing asks a model. Joints are always found by
name or id, never by position in qpos (scenes add loose free bodies; some joints are unnamed).
"""

from __future__ import annotations

import math

import attrs
import mujoco
import numpy as np

from crisp.errors import CrispError, UnknownNameError
from crisp.morphology import classify_groups, describe
from crisp.profile import Follower, Joint, RobotProfile, Uncommandable

#: Span given to an actuated joint that has no limits at all (hinge in rad, slide in m).
DEFAULT_SPAN = {"hinge": (-math.pi, math.pi), "slide": (-0.1, 0.1)}
#: Keyframes taken as the simulator default pose, in order of preference.
DEFAULT_KEYFRAMES = ("home", "stand")

_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)
_BALL = int(mujoco.mjtJoint.mjJNT_BALL)
_FREE = int(mujoco.mjtJoint.mjJNT_FREE)


def name_of(model: mujoco.MjModel, obj: mujoco.mjtObj, index: int, fallback: str) -> str:
    """The element's name, or ``fallback#index`` when it is unnamed."""
    return mujoco.mj_id2name(model, obj, index) or f"{fallback}#{index}"


def joint_name(model: mujoco.MjModel, j: int) -> str:
    return name_of(model, mujoco.mjtObj.mjOBJ_JOINT, j, "joint")


def body_name(model: mujoco.MjModel, b: int) -> str:
    return name_of(model, mujoco.mjtObj.mjOBJ_BODY, b, "body")


def actuator_joints(model: mujoco.MjModel, a: int) -> list[tuple[int, float]]:
    """(joint id, coefficient) pairs actuator ``a`` drives: its joint (coefficient 1), or
    the joints of its fixed tendon with their tendon coefficients; [] otherwise."""
    trn, target = int(model.actuator_trntype[a]), int(model.actuator_trnid[a, 0])
    if trn in (int(mujoco.mjtTrn.mjTRN_JOINT), int(mujoco.mjtTrn.mjTRN_JOINTINPARENT)):
        return [(target, 1.0)]
    if trn == int(mujoco.mjtTrn.mjTRN_TENDON):
        start, count = model.tendon_adr[target], model.tendon_num[target]
        return [(int(model.wrap_objid[w]), float(model.wrap_prm[w]))
                for w in range(start, start + count)
                if int(model.wrap_type[w]) == int(mujoco.mjtWrap.mjWRAP_JOINT)]
    return []


def _actuated_joints(model: mujoco.MjModel) -> dict[int, int]:
    """joint id -> id of the first actuator driving it (joint or fixed-tendon transmission)."""
    driven: dict[int, int] = {}
    for a in range(model.nu):
        for j, _ in actuator_joints(model, a):
            driven.setdefault(j, a)
    return driven


def _is_velocity_actuator(model: mujoco.MjModel, a: int) -> bool:
    # velocity servo: bias = -kv * qdot, no position term
    return float(model.actuator_biasprm[a, 1]) == 0.0 and float(model.actuator_biasprm[a, 2]) != 0.0


def is_position_actuator(model: mujoco.MjModel, a: int) -> bool:
    return float(model.actuator_biasprm[a, 1]) != 0.0


def _couplings(model: mujoco.MjModel) -> dict[int, tuple[int, float, float]]:
    """follower joint id -> (leader joint id, ratio, offset) from joint equality constraints."""
    pairs: dict[int, tuple[int, float, float]] = {}
    for e in range(model.neq):
        if int(model.eq_type[e]) != int(mujoco.mjtEq.mjEQ_JOINT):
            continue
        j1, j2 = int(model.eq_obj1id[e]), int(model.eq_obj2id[e])
        if j2 < 0:
            continue  # joint locked to a constant: reported as uncommandable below
        c0, c1 = float(model.eq_data[e, 0]), float(model.eq_data[e, 1])
        # MuJoCo's polycoef is about reference positions: q1 - ref1 = c0 + c1 (q2 - ref2)
        ref1 = float(model.qpos0[model.jnt_qposadr[j1]])
        ref2 = float(model.qpos0[model.jnt_qposadr[j2]])
        pairs[j1] = (j2, c1, c0 + ref1 - c1 * ref2)
    # resolve chains (l0 follows l1 follows l2 follows l3) to the ultimate leader
    resolved: dict[int, tuple[int, float, float]] = {}
    for follower in pairs:
        leader, ratio, offset = pairs[follower]
        seen = {follower}
        while leader in pairs and leader not in seen:
            seen.add(leader)
            nxt, r2, o2 = pairs[leader]
            ratio, offset, leader = ratio * r2, offset + ratio * o2, nxt
        resolved[follower] = (leader, ratio, offset)
    return resolved


def keyframe_index(model: mujoco.MjModel, keyframe: str | None) -> int:
    names = [name_of(model, mujoco.mjtObj.mjOBJ_KEY, k, "key") for k in range(model.nkey)]
    if keyframe:
        if keyframe not in names:
            known = ", ".join(names) if names else "none (the model has no keyframes)"
            raise UnknownNameError(f"keyframe {keyframe!r} not in the model; known: {known}")
        return names.index(keyframe)
    for wanted in DEFAULT_KEYFRAMES:
        if wanted in names:
            return names.index(wanted)
    return -1


def default_qpos(model: mujoco.MjModel, key: int) -> np.ndarray:
    """qpos of the default pose: the keyframe's qpos, or qpos0; a ctrl-only keyframe
    (qpos equal to qpos0, as in Stretch's ``home``) is turned into joint values through
    its position actuators."""
    qpos0 = model.qpos0.copy()
    if key < 0:
        return qpos0
    qpos = model.key_qpos[key].copy()
    if not np.allclose(qpos, qpos0) or model.nu == 0:
        return qpos
    ctrl = model.key_ctrl[key]
    for a in range(model.nu):
        joints = actuator_joints(model, a) if is_position_actuator(model, a) else []
        if joints:  # a tendon's length is shared equally by its joints
            share = float(ctrl[a]) / max(sum(coef for _, coef in joints), 1e-9)
            for j, _ in joints:
                qpos[model.jnt_qposadr[j]] = share
    return qpos


def _chain(model: mujoco.MjModel, body: int) -> tuple[str, ...]:
    names = []
    while body > 0:
        names.append(body_name(model, body))
        body = int(model.body_parentid[body])
    return tuple(reversed(names))


def robot_root_body(model: mujoco.MjModel, joint_ids: list[int]) -> int:
    """The child of the world whose subtree holds most of the given joints."""
    counts: dict[int, int] = {}
    for j in joint_ids:
        counts[int(model.body_rootid[model.jnt_bodyid[j]])] = (
            counts.get(int(model.body_rootid[model.jnt_bodyid[j]]), 0) + 1
        )
    return max(counts, key=lambda b: counts[b]) if counts else 0


def _axes_in_base_frame(
    model: mujoco.MjModel, qpos: np.ndarray, joint_ids: list[int]
) -> dict[int, tuple[float, float, float]]:
    """Each joint's axis in its robot's root-body frame at the default pose, so that
    "yaw" means about the robot's vertical and "pitch" about its side-to-side axis."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    out = {}
    for j in joint_ids:
        root = int(model.body_rootid[model.jnt_bodyid[j]])
        rot = data.xmat[root].reshape(3, 3)
        out[j] = tuple(float(x) for x in rot.T @ data.xaxis[j])
    return out


def analyze(
    model: mujoco.MjModel, *, robot: str, source: str, keyframe: str | None = None
) -> RobotProfile:
    """The RobotProfile of ``model``: joint set J, limits, default pose, groups, morphology.

    Args:
        model: the compiled model (robot alone or inside a scene).
        robot: the robot's name for messages and records.
        source: where the model came from, kept on the profile.
        keyframe: keyframe to take as the default pose; ``home``/``stand`` when present.
    """
    warnings: list[str] = []
    driven = _actuated_joints(model)
    couplings = _couplings(model)
    key = keyframe_index(model, keyframe)
    qpos = default_qpos(model, key)

    if model.nu > 0:
        candidates = sorted(driven)
        for f, (leader, _, _) in couplings.items():
            if leader in driven and f not in candidates:
                candidates.append(f)
    else:
        candidates = [
            j for j in range(model.njnt)
            if int(model.jnt_type[j]) in (_HINGE, _SLIDE) and model.jnt_limited[j]
        ]
        warnings.append("model has no actuators: J is every limited hinge/slide joint")
    candidate_set = set(candidates)

    axes = _axes_in_base_frame(model, qpos, candidates)
    joints_out: list[tuple[int, dict]] = []
    followers: list[Follower] = []
    uncommandable: list[Uncommandable] = []
    for j in range(model.njnt):
        jtype = int(model.jnt_type[j])
        name = joint_name(model, j)
        if jtype == _FREE:
            continue
        kind = "hinge" if jtype == _HINGE else "slide" if jtype == _SLIDE else "ball"
        if jtype == _BALL:
            uncommandable.append(Uncommandable(name, "ball", "ball joint: not commandable"))
            continue
        if j in couplings:
            leader, ratio, offset = couplings[j]
            followers.append(Follower(name, joint_name(model, leader), ratio, offset))
            continue
        if j not in candidate_set:
            uncommandable.append(Uncommandable(name, kind, "passive: no actuator drives it"))
            continue
        act = driven.get(j, -1)
        limited = bool(model.jnt_limited[j])
        if not limited and act >= 0 and _is_velocity_actuator(model, act):
            uncommandable.append(Uncommandable(
                name, kind, "wheel: velocity-driven and unlimited; the base stays put in playback"
            ))
            continue
        if limited:
            lower, upper = (float(v) for v in model.jnt_range[j])
            limit_source = "range"
        elif act >= 0 and model.actuator_ctrllimited[act] and is_position_actuator(model, act):
            lower, upper = (float(v) for v in model.actuator_ctrlrange[act])
            limit_source = "ctrlrange"
        else:
            lower, upper = DEFAULT_SPAN[kind]
            limit_source = "default-span"
            warnings.append(
                f"joint {name!r} is unlimited; using the default span [{lower}, {upper}]"
            )
        raw_default = float(qpos[model.jnt_qposadr[j]])
        default = min(max(raw_default, lower), upper)
        if not math.isclose(default, raw_default, abs_tol=1e-9):
            warnings.append(
                f"joint {name!r}: default {raw_default:g} is outside [{lower:g}, {upper:g}];"
                f" clipped to {default:g}"
            )
        body = int(model.jnt_bodyid[j])
        joints_out.append((j, dict(
            name=name, kind=kind, unit="rad" if kind == "hinge" else "m",
            lower=lower, upper=upper, default=default, body=body_name(model, body),
            chain=_chain(model, body),
            actuator=name_of(model, mujoco.mjtObj.mjOBJ_ACTUATOR, act, "actuator")
            if act >= 0 else "",
            limit_source=limit_source, axis=axes[j],
        )))
    if not joints_out:
        raise CrispError(
            f"robot {robot!r} has no commandable joint (no actuated or limited hinge/slide"
            " joint); add <actuator> elements or joint ranges to the model"
        )

    groups = classify_groups([spec for _, spec in joints_out])
    joints = tuple(Joint(group=groups[spec["name"]], **spec) for _, spec in joints_out)
    root = robot_root_body(model, [j for j, _ in joints_out])
    free = [
        j for j in range(model.njnt)
        if int(model.jnt_type[j]) == _FREE and int(model.jnt_bodyid[j]) == root
    ]
    base_pose: tuple[float, ...] = ()
    if free:
        adr = model.jnt_qposadr[free[0]]
        base_pose = tuple(float(x) for x in qpos[adr:adr + 7])
    profile = RobotProfile(
        robot=robot, source=source, joints=joints, followers=followers,
        uncommandable=uncommandable, floating_base=bool(free), base_body=body_name(model, root),
        base_pose=base_pose, keyframe=name_of(model, mujoco.mjtObj.mjOBJ_KEY, key, "key")
        if key >= 0 else "", warnings=tuple(warnings),
    )
    return attrs.evolve(profile, morphology=describe(profile))
