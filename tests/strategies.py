"""Hand-built robot profiles and hypothesis strategies shared by the motion tests."""

from __future__ import annotations

from hypothesis import strategies as st

from crisp.motion import MotionProgram, Oscillation, Plan, Step, StepMotion
from crisp.profile import Follower, Joint, RobotProfile, Uncommandable
from crisp.records import MAX_OSCILLATION_HZ

# Real Unitree G1 (menagerie unitree_g1) hinge names and ranges, free joint skipped.
G1_JOINTS = (
    ("left_hip_pitch_joint", -2.5307, 2.8798),
    ("left_hip_roll_joint", -0.5236, 2.9671),
    ("left_hip_yaw_joint", -2.7576, 2.7576),
    ("left_knee_joint", -0.087267, 2.8798),
    ("left_ankle_pitch_joint", -0.87267, 0.5236),
    ("left_ankle_roll_joint", -0.2618, 0.2618),
    ("right_hip_pitch_joint", -2.5307, 2.8798),
    ("right_hip_roll_joint", -2.9671, 0.5236),
    ("right_hip_yaw_joint", -2.7576, 2.7576),
    ("right_knee_joint", -0.087267, 2.8798),
    ("right_ankle_pitch_joint", -0.87267, 0.5236),
    ("right_ankle_roll_joint", -0.2618, 0.2618),
    ("waist_yaw_joint", -2.618, 2.618),
    ("waist_roll_joint", -0.52, 0.52),
    ("waist_pitch_joint", -0.52, 0.52),
    ("left_shoulder_pitch_joint", -3.0892, 2.6704),
    ("left_shoulder_roll_joint", -1.5882, 2.2515),
    ("left_shoulder_yaw_joint", -2.618, 2.618),
    ("left_elbow_joint", -1.0472, 2.0944),
    ("left_wrist_roll_joint", -1.97222, 1.97222),
    ("left_wrist_pitch_joint", -1.61443, 1.61443),
    ("left_wrist_yaw_joint", -1.61443, 1.61443),
    ("right_shoulder_pitch_joint", -3.0892, 2.6704),
    ("right_shoulder_roll_joint", -2.2515, 1.5882),
    ("right_shoulder_yaw_joint", -2.618, 2.618),
    ("right_elbow_joint", -1.0472, 2.0944),
    ("right_wrist_roll_joint", -1.97222, 1.97222),
    ("right_wrist_pitch_joint", -1.61443, 1.61443),
    ("right_wrist_yaw_joint", -1.61443, 1.61443),
)


def _joint(name: str, lower: float, upper: float, kind: str = "hinge",
           default: float | None = None, group: str = "body") -> Joint:
    value = min(max(0.0, lower), upper) if default is None else default
    return Joint(name=name, kind=kind, unit="rad" if kind == "hinge" else "m",
                 lower=lower, upper=upper, default=value, body=name.replace("_joint", "_link"),
                 chain=("base", name.replace("_joint", "_link")), actuator=name, group=group)


def _group(name: str) -> str:
    side = name.split("_")[0]
    part = "arm" if any(k in name for k in ("shoulder", "elbow", "wrist")) else "leg"
    return "waist" if side == "waist" else f"{side} {part}"


SMALL = RobotProfile(
    robot="tiny",
    source="tests",
    joints=(
        _joint("head_yaw", -1.5, 1.5, group="head"),
        _joint("head_pitch", -0.5, 0.8, group="head"),
        _joint("left_shoulder", -3.0, 3.0, default=0.2, group="left arm"),
        _joint("left_elbow", 0.0, 2.5, group="left arm"),
        _joint("left_wrist", -1.6, 1.6, group="left arm"),
        _joint("torso_lift", 0.0, 0.3, kind="slide", default=0.1, group="torso"),
    ),
    followers=(Follower("left_finger_mimic", "left_wrist", ratio=0.5, offset=0.1),),
    uncommandable=(Uncommandable("camera_mount", "ball", "ball joints cannot be commanded"),),
)

G1 = RobotProfile(
    robot="unitree_g1",
    source="tests",
    joints=tuple(_joint(n, lo, hi, group=_group(n)) for n, lo, hi in G1_JOINTS),
    floating_base=True,
)

PROFILES = (SMALL, G1)


@st.composite
def oscillations(draw, profile: RobotProfile, duration: float, joint: str) -> Oscillation:
    """An oscillation of ``joint`` no faster than MAX_OSCILLATION_HZ over ``duration``."""
    j = profile.joint(joint)
    amplitude = draw(st.floats(0.02 * j.half_range, 0.6 * j.half_range))
    top = min(3.0, MAX_OSCILLATION_HZ * duration - 0.3)
    if draw(st.booleans()) and top > 0.5:
        return Oscillation(joint, amplitude, cycles=draw(st.floats(0.5, top)))
    hz = draw(st.floats(0.5 / duration, min(3.0, MAX_OSCILLATION_HZ - 0.3 / duration)))
    return Oscillation(joint, amplitude, frequency_hz=hz)


@st.composite
def step_motions(draw, profile: RobotProfile, step: int, start: float, *,
                 beyond_limits: float = 0.2, continuous: bool | None = None) -> StepMotion:
    """A step at ``start``: a few targets (some up to ``beyond_limits`` of the range
    outside the limits) and, when ``continuous`` allows, oscillations."""
    names = profile.joint_names
    duration = draw(st.floats(0.3, 2.0))
    chosen = draw(st.lists(st.sampled_from(names), max_size=3, unique=True))
    targets = {}
    for n in chosen:
        j = profile.joint(n)
        pad = beyond_limits * (j.upper - j.lower)
        targets[n] = draw(st.floats(j.lower - pad, j.upper + pad))
    n_osc = 0 if continuous is False else draw(st.integers(1 if continuous else 0, 2))
    osc_joints = draw(st.lists(st.sampled_from(names), min_size=n_osc, max_size=n_osc,
                               unique=True))
    oscs = tuple(draw(oscillations(profile, duration, n)) for n in osc_joints)
    return StepMotion(step, start, start + duration, targets, oscs, f"step {step}")


@st.composite
def programs(draw, profile: RobotProfile, max_steps: int = 4, **kwargs) -> MotionProgram:
    """A valid program for ``profile``: 1..max_steps steps, with gaps at times."""
    n = draw(st.integers(1, max_steps))
    t = draw(st.sampled_from([0.0, 0.0, 0.25]))
    steps = []
    for k in range(1, n + 1):
        sm = draw(step_motions(profile, k, t, **kwargs))
        steps.append(sm)
        t = sm.end + draw(st.sampled_from([0.0, 0.0, 0.0, 0.4, 1 / 7]))
    return MotionProgram(tuple(steps), robot=profile.robot, action="test behaviour")


texts = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), min_size=1,
                max_size=20).filter(lambda s: s.strip())


@st.composite
def plans(draw) -> Plan:
    """A valid plan: consecutive steps, optional gaps, finite times."""
    n = draw(st.integers(1, 5))
    t = draw(st.floats(0.0, 2.0))
    steps = []
    for k in range(1, n + 1):
        d = draw(st.floats(0.01, 5.0))
        steps.append(Step(k, draw(texts), t, t + d))
        t = t + d + draw(st.floats(0.0, 1.0))
    return Plan(draw(texts), tuple(steps))
