"""Body-part groups, DOF counts and the morphology summary (paper §III-A: "Each arm has 7-DOF")."""

from __future__ import annotations

import re

import mujoco
import pytest
from conftest import DUCK

from crisp.morphology import axis_word, classify_groups, describe, tokens
from crisp.profile import Joint, RobotProfile


def sentence_about(text: str, word: str) -> str:
    """The one sentence of ``text`` that starts with 'The <word>'."""
    found = [s for s in re.split(r"(?<=\.) ", text) if s.startswith(f"The {word} ")]
    assert len(found) == 1, (word, text)
    return found[0]


@pytest.mark.menagerie
def test_g1_groups_and_dof(robots):
    profile = robots("unitree_g1").profile
    groups = profile.groups
    assert {g: len(n) for g, n in groups.items()} == {
        "left leg": 6, "right leg": 6, "waist": 3, "left arm": 7, "right arm": 7}
    for side in ("left", "right"):
        assert all(n.startswith(f"{side}_") for n in groups[f"{side} arm"] + groups[f"{side} leg"])
        assert all(re.match(f"{side}_(shoulder|elbow|wrist)", n) for n in groups[f"{side} arm"])
        assert all(re.match(f"{side}_(hip|knee|ankle)", n) for n in groups[f"{side} leg"])
    text = profile.morphology
    assert "Each arm has 7-DOF" in text and "Each leg has 6-DOF" in text
    waist = sentence_about(text, "waist")
    assert all(a in waist for a in ("pitch", "roll", "yaw"))
    assert text.startswith("unitree_g1 has 29 commandable joints on a floating base")


def test_tabletop_groups_and_summary(robots):
    profile = robots("tabletop").profile
    assert {g: len(n) for g, n in profile.groups.items()} == {
        "torso": 1, "head": 2, "left arm": 4, "right arm": 4}
    text = profile.morphology
    assert "Each arm has 4-DOF" in text and "fixed base" in text
    head = sentence_about(text, "head")
    assert "yaw" in head and "pitch" in head  # head_pan about z, head_tilt about y
    assert "yaw" in sentence_about(text, "torso")


@pytest.mark.menagerie
def test_duck_groups(robots):
    profile = robots(str(DUCK)).profile
    assert {g: len(n) for g, n in profile.groups.items()} == {"left leg": 5, "head": 4, "right leg": 5}
    assert "Each leg has 5-DOF" in profile.morphology
    assert "The head has 4-DOF" in profile.morphology


@pytest.mark.menagerie
def test_tiago_groups_and_slides(robots):
    profile = robots("pal_tiago").profile
    assert {g: len(n) for g, n in profile.groups.items()} == {"torso": 1, "head": 2, "arm": 7, "gripper": 2}
    text = profile.morphology
    assert "The arm has 7-DOF" in text
    assert "torso_lift_joint, in metres" in sentence_about(text, "torso")
    assert "up/down" in sentence_about(text, "torso")
    assert "wheeled mobile base (2 wheels)" in text


@pytest.mark.menagerie
def test_stretch_summary_mentions_lift_couplings_and_wheels(robots):
    robot = robots("hello_robot_stretch_3")
    profile, model = robot.profile, robot.model
    text = profile.morphology
    # the lift's axis in the base frame is vertical, by MuJoCo's own kinematics
    data = mujoco.MjData(model)
    data.qpos[:] = robot.qpos()
    mujoco.mj_kinematics(model, data)
    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "joint_lift")
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base_link")
    axis = data.xmat[base].reshape(3, 3).T @ data.xaxis[j]
    assert abs(axis[2]) > 0.99
    assert "slides up/down" in text and "joint_lift, in metres" in text
    assert "wheeled mobile base (2 wheels)" in text
    assert "joint_arm_l3 drives joint_arm_l2, joint_arm_l1, joint_arm_l0" in text
    assert "joint_gripper_slide drives joint_gripper_finger_left_open" in text
    # joint_arm_l3 is link 3 of the arm, not a left-side part
    assert profile.joint("joint_arm_l3").group == "arm"


@pytest.mark.menagerie
def test_google_robot_single_arm_and_gripper(robots):
    profile = robots("google_robot").profile
    groups = profile.groups
    assert groups["torso"] == ("joint_torso",)
    assert set(groups["gripper"]) == {"joint_gripper", "joint_finger_right", "joint_finger_left"}
    assert len(groups["arm"]) == 5
    assert "fixed base" in profile.morphology


@pytest.mark.parametrize("source", ["tabletop", pytest.param("unitree_g1", marks=pytest.mark.menagerie)])
def test_summary_counts_match_the_groups(robots, source):
    profile = robots(source).profile
    text = profile.morphology
    total = 0
    for m in re.finditer(r"(Each|The) (\w+(?: \w+)?) has (\d+)-DOF", text):
        total += int(m.group(3)) * (2 if m.group(1) == "Each" else 1)
    for m in re.finditer(r"The (\w+) can move along the ([\w ,]+) ax[ie]s", text):
        total += len(re.findall(r"roll|pitch|yaw", m.group(2)))
    assert total == len(profile.joints)


def test_tokens_and_sides():
    assert tokens("left_shoulder_pitch_joint") == ["left", "shoulder", "pitch", "joint"]
    assert tokens("joint_arm_l3") == ["joint", "arm", "l", "3"]
    assert tokens("LeftHip2") == ["lefthip", "2"]
    groups = classify_groups([
        {"name": "l_hip", "chain": ("pelvis",)},
        {"name": "joint_arm_l3", "chain": ("base", "link_arm_l3")},
        {"name": "r_knee", "chain": ("pelvis",)},
    ])
    assert groups == {"l_hip": "left leg", "joint_arm_l3": "arm", "r_knee": "right leg"}


def test_groups_fall_back_to_the_body_chain():
    groups = classify_groups([
        {"name": "j1", "chain": ("torso", "left_upper_arm")},
        {"name": "j2", "chain": ("torso", "right_upper_arm")},
        {"name": "j3", "chain": ("base", "thing")},  # no part named anywhere
        {"name": "gripper_right_finger", "chain": ("torso",)},
    ])
    assert groups == {"j1": "left arm", "j2": "right arm", "j3": "body",
                      "gripper_right_finger": "right gripper"}
    one_armed = classify_groups([
        {"name": "shoulder", "chain": ("torso",)},
        {"name": "gripper_right_finger", "chain": ("torso",)},  # one-armed robot: no side
        {"name": "caster_wheel", "chain": ("base",)},
    ])
    assert one_armed == {"shoulder": "arm", "gripper_right_finger": "gripper", "caster_wheel": "base"}


def test_axis_words():
    assert axis_word("waist_roll_joint", "hinge", (0, 0, 1)) == "roll"  # the name wins
    assert axis_word("spin", "hinge", (0, 0, -1)) == "yaw"
    assert axis_word("nod", "hinge", (0.1, 0.9, 0)) == "pitch"
    assert axis_word("twist", "hinge", (1, 0, 0)) == "roll"
    assert axis_word("lift", "slide", (0, 0, 1)) == "slides up/down"
    assert axis_word("reach", "slide", (1, 0, 0)) == "slides forward/back"
    assert axis_word("gripper_slide", "slide", (0, 1, 0)) == "opens/closes"


def _joint(name, group, axis=(0.0, 0.0, 1.0), kind="hinge"):
    return Joint(name=name, kind=kind, unit="rad" if kind == "hinge" else "m", lower=-1, upper=1,
                 default=0, body=name, chain=(name,), actuator=name, group=group, axis=axis)


def test_describe_unequal_arms_are_described_separately():
    profile = RobotProfile(robot="lopsided", source="x", joints=[
        _joint("left_shoulder", "left arm"), _joint("left_elbow", "left arm"),
        _joint("right_shoulder", "right arm")])
    text = describe(profile)
    assert "Each arm" not in text
    assert "The left arm has 2-DOF" in text and "The right arm has 1-DOF" in text
    assert text.startswith("lopsided has 3 commandable joints on a fixed base.")


def test_describe_head_with_repeated_axes_lists_dof():
    profile = RobotProfile(robot="r", source="x", joints=[
        _joint("neck_a", "head", (0, 1, 0)), _joint("neck_b", "head", (0, 1, 0))])
    assert "The head has 2-DOF" in describe(profile)
    assert "can move along" not in describe(profile)
