"""Safety report of a trajectory, no model needed: self-collisions, speed, jerk, limits.

Self-collision = contact between two of the robot's own geoms. MuJoCo's collision
filter already honours contype/conaffinity, <exclude> and parent/child bodies; pairs that
already touch in the default pose (resting contacts, e.g. a hand on the hip) are not
reported as collisions of the behaviour.
"""

from __future__ import annotations

import attrs
import mujoco
import numpy as np

from crisp.fileio import write_json_atomic

#: Penetration (m) beyond which a contact counts as a collision.
PENETRATION_TOL = 1e-3
#: Distance (in the joint's unit) from a limit that counts as "at the limit".
LIMIT_TOL = 1e-3


@attrs.frozen
class Collision:
    """A self-collision: two bodies interpenetrating during an interval."""

    body1: str
    body2: str
    start: float
    end: float
    max_depth: float


@attrs.frozen
class JointSafety:
    """Per-joint figures: peak |velocity| (unit/s), peak |jerk| (unit/s³), time at a limit (s)."""

    joint: str
    peak_speed: float
    peak_jerk: float
    time_at_limit: float


@attrs.frozen
class SafetyReport:
    """Data for the kinematic critic.

    Attributes:
        collisions: self-collisions, merged over consecutive samples.
        joints: speed / jerk / limit figures per joint of J.
        samples_checked: how many states were collision-checked.
    """

    collisions: tuple[Collision, ...] = attrs.field(converter=tuple)
    joints: tuple[JointSafety, ...] = attrs.field(converter=tuple)
    samples_checked: int = 0

    @property
    def self_colliding(self) -> bool:
        return bool(self.collisions)

    def to_dict(self) -> dict:
        return attrs.asdict(self)

    def save(self, path) -> None:
        write_json_atomic(path, self.to_dict())


def _robot_bodies(model: mujoco.MjModel, root_body: str) -> set[int]:
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, root_body)
    return {b for b in range(model.nbody) if int(model.body_rootid[b]) == root}


def _contact_pairs(model, data, bodies: set[int]) -> dict[tuple[int, int], float]:
    pairs: dict[tuple[int, int], float] = {}
    for i in range(data.ncon):
        c = data.contact[i]
        b1, b2 = int(model.geom_bodyid[c.geom1]), int(model.geom_bodyid[c.geom2])
        if b1 == b2 or b1 not in bodies or b2 not in bodies:
            continue
        depth = -float(c.dist)
        if depth > PENETRATION_TOL:
            key = (min(b1, b2), max(b1, b2))
            pairs[key] = max(pairs.get(key, 0.0), depth)
    return pairs


def self_collisions(robot, playback, stride: int = 1) -> tuple[list[Collision], int]:
    """Self-collisions along a playback, checking every ``stride``-th state."""
    model = robot.model
    data = mujoco.MjData(model)
    bodies = _robot_bodies(model, robot.profile.base_body)
    data.qpos[:] = robot.qpos()
    mujoco.mj_forward(model, data)
    resting = set(_contact_pairs(model, data, bodies))
    open_: dict[tuple[int, int], list[float]] = {}
    done: list[Collision] = []
    indices = list(range(0, len(playback.times), stride))
    for i in indices:
        data.qpos[:] = playback.qpos[i]
        mujoco.mj_forward(model, data)
        t = float(playback.times[i])
        now = {k: d for k, d in _contact_pairs(model, data, bodies).items() if k not in resting}
        for key, depth in now.items():
            span = open_.setdefault(key, [t, t, 0.0])
            span[1], span[2] = t, max(span[2], depth)
        for key in [k for k in open_ if k not in now]:
            start, end, depth = open_.pop(key)
            done.append(Collision(model.body(key[0]).name, model.body(key[1]).name, start, end, depth))
    for key, (start, end, depth) in open_.items():
        done.append(Collision(model.body(key[0]).name, model.body(key[1]).name, start, end, depth))
    return sorted(done, key=lambda c: (c.start, c.body1, c.body2)), len(indices)


def joint_figures(trajectory, profile) -> list[JointSafety]:
    """Peak speed and jerk (finite differences on the samples) and time at a limit."""
    t = trajectory.times
    out = []
    dt = np.diff(t)
    for k, name in enumerate(trajectory.joint_names):
        q = trajectory.values[:, k]
        joint = profile.joint(name)
        v = np.diff(q) / dt if len(q) > 1 else np.zeros(1)
        a = np.diff(v) / dt[1:] if len(v) > 1 else np.zeros(1)
        j = np.diff(a) / dt[2:] if len(a) > 1 else np.zeros(1)
        at_limit = (q <= joint.lower + LIMIT_TOL) | (q >= joint.upper - LIMIT_TOL)
        weights = np.append(dt, 0.0)
        out.append(JointSafety(name, float(np.abs(v).max(initial=0.0)), float(np.abs(j).max(initial=0.0)),
                               float((weights * at_limit).sum())))
    return out


def safety_report(robot, trajectory, playback, stride: int = 1) -> SafetyReport:
    collisions, checked = self_collisions(robot, playback, stride)
    return SafetyReport(collisions, joint_figures(trajectory, robot.profile), checked)
