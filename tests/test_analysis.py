"""The Robot Structure Analyzer (paper §III-A) against what MuJoCo itself reports.

The source of truth is MuJoCo (jnt_range, actuator transmissions, keyframes, equality
residuals) and the independent facts in MENAGERIE_ROOT/robots.json, never crisp's own code.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from conftest import MENAGERIE, PAPER_ROBOTS
from hypothesis import given, settings
from profile_strategies import joints, profiles

from crisp.analysis import analyze
from crisp.errors import CrispError
from crisp.profile import Joint, RobotProfile
from crisp.robot import Robot

ALL_ROBOTS = ["tabletop", *PAPER_ROBOTS]
_FACTS: dict | None = None


def facts(source: str) -> dict:
    """robots.json's entry for a paper robot (menagerie name or path)."""
    global _FACTS
    if _FACTS is None:
        _FACTS = json.loads((MENAGERIE / "robots.json").read_text())["robots"]
    return _FACTS[Path(source).name]


def robot_param(source: str):
    marks = [] if source == "tabletop" else [pytest.mark.menagerie]
    return pytest.param(source, marks=marks, id=Path(source).name)


ROBOT_PARAMS = [robot_param(s) for s in ALL_ROBOTS]
PAPER_PARAMS = [robot_param(s) for s in PAPER_ROBOTS]


def jid(model: mujoco.MjModel, name: str) -> int:
    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    assert j >= 0, name
    return j


def qval(model: mujoco.MjModel, qpos: np.ndarray, name: str) -> float:
    return float(qpos[model.jnt_qposadr[jid(model, name)]])


def expected_joint_set(source: str, model: mujoco.MjModel) -> list[str]:
    """J from the actuators alone: joints a position servo drives; for a tendon servo, the
    tendon's joints that no equality constraint ties to another joint. Model order."""
    if source == "tabletop":
        return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, int(model.actuator_trnid[a, 0]))
                for a in range(model.nu)]
    f = facts(source)
    tied = {e["joint1"] for e in f["equalities"] if e["type"] == "joint"}
    tendons = {t["name"]: [j for j, _ in t["joints"]] for t in f["tendons"]}
    out: list[str] = []
    for a in f["actuators"]:
        if a["kind"] == "velocity":
            continue
        if a["transmission"] == "joint":
            out.append(a["target"])
        else:
            out += [j for j in tendons[a["target"]] if j not in tied]
    return sorted(out, key=lambda n: jid(model, n))


@pytest.mark.parametrize("source", ROBOT_PARAMS)
def test_joint_set_is_what_the_actuators_drive(robots, source):
    robot = robots(source)
    assert list(robot.profile.joint_names) == expected_joint_set(source, robot.model)


@pytest.mark.parametrize("source", ROBOT_PARAMS)
def test_limits_are_mujocos_joint_ranges(robots, source):
    robot = robots(source)
    model = robot.model
    facts_range = {}
    if source != "tabletop":
        facts_range = {j["name"]: j["range"] for j in facts(source)["joints"] if j.get("range")}
    for joint in robot.profile.joints:
        j = jid(model, joint.name)
        assert model.jnt_limited[j], joint.name
        assert (joint.lower, joint.upper) == tuple(float(v) for v in model.jnt_range[j])
        assert joint.limit_source == "range"
        if facts_range:
            assert joint.lower == pytest.approx(facts_range[joint.name][0], abs=1e-5)
            assert joint.upper == pytest.approx(facts_range[joint.name][1], abs=1e-5)
        kind = {int(mujoco.mjtJoint.mjJNT_HINGE): "hinge", int(mujoco.mjtJoint.mjJNT_SLIDE): "slide"}
        assert joint.kind == kind[int(model.jnt_type[j])]
        assert joint.unit == ("rad" if joint.kind == "hinge" else "m")
        assert joint.body == mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.jnt_bodyid[j])
        assert joint.chain[-1] == joint.body and joint.chain[0] == robot.profile.base_body


@pytest.mark.parametrize("source", ROBOT_PARAMS)
def test_each_joint_names_the_actuator_that_drives_it(robots, source):
    robot = robots(source)
    model = robot.model
    by_target: dict[str, str] = {}
    for a in range(model.nu):
        if int(model.actuator_trntype[a]) != int(mujoco.mjtTrn.mjTRN_JOINT):
            continue
        target = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, int(model.actuator_trnid[a, 0]))
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or f"actuator#{a}"
        by_target.setdefault(target, name)
    for joint in robot.profile.joints:
        if joint.name in by_target:
            assert joint.actuator == by_target[joint.name]
        else:  # Stretch's arm: the tendon servo "arm" drives joint_arm_l3
            assert (joint.name, joint.actuator) == ("joint_arm_l3", "arm")


@pytest.mark.parametrize("source", ROBOT_PARAMS)
def test_defaults_are_the_keyframe_or_qpos0_clipped_into_the_limits(robots, source):
    robot = robots(source)
    model = robot.model
    if source == "tabletop":
        wanted = "home"
    else:
        keys = facts(source)["keyframes"]["scene_file"]
        wanted = next((k for k in ("home", "stand") if k in keys), "")
    assert robot.profile.keyframe == wanted
    data = mujoco.MjData(model)
    if wanted:
        mujoco.mj_resetDataKeyframe(model, data, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, wanted))
    else:
        mujoco.mj_resetData(model, data)
    ctrl_only = bool(wanted) and np.allclose(data.qpos, model.qpos0)
    for joint in robot.profile.joints:
        assert joint.lower <= joint.default <= joint.upper
        if not ctrl_only:
            raw = qval(model, data.qpos, joint.name)
            assert joint.default == pytest.approx(min(max(raw, joint.lower), joint.upper), abs=1e-12)


@pytest.mark.menagerie
def test_g1_stand_keyframe_is_its_default_pose(robots):
    robot = robots("unitree_g1")
    model = robot.model
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "stand")
    d = robot.profile.defaults
    assert d["left_elbow_joint"] == pytest.approx(qval(model, model.key_qpos[key], "left_elbow_joint"))
    assert d["left_elbow_joint"] != 0.0  # a real keyframe, not qpos0
    assert robot.profile.base_pose[2] == pytest.approx(model.key_qpos[key][2], abs=0.01)


@pytest.mark.menagerie
def test_stretch_followers_and_uncommandable_joints(robots):
    profile = robots("hello_robot_stretch_3").profile
    J = set(profile.joint_names)
    follows = {f.name: (f.leader, f.ratio, f.offset) for f in profile.followers}
    assert follows == {
        "joint_arm_l0": ("joint_arm_l3", 1.0, 0.0),
        "joint_arm_l1": ("joint_arm_l3", 1.0, 0.0),
        "joint_arm_l2": ("joint_arm_l3", 1.0, 0.0),
        "joint_gripper_finger_left_open": ("joint_gripper_slide", 10.0, 0.0),
        "joint_gripper_finger_right_open": ("joint_gripper_slide", 10.0, 0.0),
    }
    assert not J & set(follows)
    assert {"joint_arm_l3", "joint_gripper_slide", "joint_lift"} <= J
    reasons = {u.name: u.reason for u in profile.uncommandable}
    assert set(reasons) == {"joint_left_wheel", "joint_right_wheel", "rubber_left_x", "rubber_left_y",
                            "rubber_right_x", "rubber_right_y", "joint_head_nav_cam"}
    assert not J & set(reasons)
    assert all(reasons[n].startswith("wheel") for n in ("joint_left_wheel", "joint_right_wheel"))
    assert all("passive" in reasons[n] for n in reasons if "wheel" not in n)
    assert profile.floating_base and profile.base_body == "base_link"


@pytest.mark.menagerie
def test_stretch_ctrl_only_home_keyframe_gives_lift_06(robots):
    robot = robots("hello_robot_stretch_3")
    model = robot.model
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    assert np.allclose(model.key_qpos[key], model.qpos0)  # the quirk: ctrl only
    ctrl = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a): float(model.key_ctrl[key, a])
            for a in range(model.nu)}
    d = robot.profile.defaults
    assert d["joint_lift"] == pytest.approx(0.6) == pytest.approx(ctrl["lift"])
    # the arm servo commands the tendon extend = l0 + l1 + l2 + l3, shared equally
    assert d["joint_arm_l3"] == pytest.approx(ctrl["arm"] / 4)
    q = robot.qpos()
    for name in ("joint_arm_l0", "joint_arm_l1", "joint_arm_l2", "joint_arm_l3"):
        assert qval(model, q, name) == pytest.approx(ctrl["arm"] / 4)


@pytest.mark.menagerie
def test_stretch_other_keyframe_by_option(robots):
    base = robots("hello_robot_stretch_3")
    stow = Robot.load(base.model, keyframe="stow", name="stretch")
    model = base.model
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "stow")
    lift = next(a for a in range(model.nu)
                if mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) == "lift")
    assert stow.profile.keyframe == "stow"
    assert stow.profile.defaults["joint_lift"] == pytest.approx(model.key_ctrl[key, lift])
    assert stow.profile.defaults != base.profile.defaults


@pytest.mark.menagerie
def test_stretch_posing_satisfies_mujocos_equality_constraints(robots):
    robot = robots("hello_robot_stretch_3")
    model = robot.model
    data = mujoco.MjData(model)
    data.qpos[:] = robot.qpos({"joint_arm_l3": 0.1, "joint_gripper_slide": 0.03})
    mujoco.mj_forward(model, data)
    eq_rows = data.efc_type == int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)
    assert eq_rows.sum() == 5
    assert np.abs(data.efc_pos[eq_rows]).max() < 1e-9
    assert qval(model, data.qpos, "joint_gripper_finger_left_open") == pytest.approx(0.3)
    assert qval(model, data.qpos, "joint_arm_l0") == pytest.approx(0.1)


@pytest.mark.menagerie
def test_stretch_scene_objects_are_not_touched(robots):
    robot = robots("hello_robot_stretch_3")
    model = robot.model
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    assert len(free) == 3  # robot base + two loose objects (nq 41)
    q = robot.qpos({"joint_lift": 1.0})
    for j in free:
        if model.body_rootid[model.jnt_bodyid[j]] == model.body_rootid[
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base_link")]:
            continue
        adr = model.jnt_qposadr[j]
        assert np.allclose(q[adr:adr + 7], model.qpos0[adr:adr + 7])


@pytest.mark.menagerie
def test_tiago_wheels_and_casters_are_uncommandable(robots):
    profile = robots("pal_tiago").profile
    f = facts("pal_tiago")
    reasons = {u.name: u.reason for u in profile.uncommandable}
    assert set(reasons) == set(f["unlimited_joints"])
    assert len([n for n in reasons if "caster" in n]) == 8
    assert all(reasons[n].startswith("wheel") for n in ("wheel_left_joint", "wheel_right_joint"))
    assert not set(reasons) & set(profile.joint_names)


def _floor_contact_distances(model: mujoco.MjModel, qpos: np.ndarray) -> list[float]:
    """Signed distances robot-floor, from MuJoCo's own collision detection (5 cm margin)."""
    m = copy.copy(model)
    m.geom_margin[:] = 0.05
    data = mujoco.MjData(m)
    data.qpos[:] = qpos
    mujoco.mj_forward(m, data)
    floor = [g for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE]
    return [float(c.dist) for c in data.contact[:data.ncon] if c.geom1 in floor or c.geom2 in floor]


def lowest_point(model: mujoco.MjModel, qpos: np.ndarray, root_body: str) -> float:
    """Lowest world z of the robot's geoms: mesh vertices, else the geom's local bounding box."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, root_body)
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    low = math.inf
    for g in range(model.ngeom):
        if model.body_rootid[model.geom_bodyid[g]] != root:
            continue
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            m = model.geom_dataid[g]
            local = model.mesh_vert[model.mesh_vertadr[m]:model.mesh_vertadr[m] + model.mesh_vertnum[m]]
        else:
            local = model.geom_aabb[g, :3] + corners * model.geom_aabb[g, 3:]
        world = data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T
        low = min(low, float(world[:, 2].min()))
    return low


@pytest.mark.menagerie
def test_tiago_rests_on_its_floor_although_qpos0_hovers(robots):
    robot = robots("pal_tiago")
    model = robot.model
    floor_z = facts("pal_tiago")["floor_z"]
    assert floor_z == pytest.approx(-0.99)
    assert lowest_point(model, robot.qpos(), robot.profile.base_body) == pytest.approx(floor_z, abs=0.01)
    assert lowest_point(model, model.qpos0, robot.profile.base_body) > floor_z + 0.5
    dists = _floor_contact_distances(model, robot.qpos())
    assert dists and min(dists) == pytest.approx(0.0, abs=0.01)
    assert _floor_contact_distances(model, model.qpos0) == []  # at qpos0 it floats ~1 m up


@pytest.mark.parametrize("source", [robot_param(s) for s in PAPER_ROBOTS if "google" not in s])
def test_floating_robots_stand_on_the_floor(robots, source):
    robot = robots(source)
    assert robot.profile.floating_base
    dists = _floor_contact_distances(robot.model, robot.qpos())
    assert dists and min(dists) == pytest.approx(0.0, abs=0.01)


@pytest.mark.menagerie
def test_google_robot_fingers_are_clipped_into_their_range_with_a_warning(robots):
    robot = robots("google_robot")
    profile = robot.profile
    outside = set(facts("google_robot")["joints_qpos0_outside_range"])
    assert outside == {"joint_finger_right", "joint_finger_left"}
    for name in ("joint_finger_right", "joint_finger_left"):
        j = profile.joint(name)
        assert (j.lower, j.upper) == (pytest.approx(0.01), pytest.approx(1.3))
        assert robot.model.qpos0[robot.model.jnt_qposadr[jid(robot.model, name)]] == 0.0
        assert j.default == pytest.approx(0.01)
        assert any(name in w and "clipped" in w for w in profile.warnings)
    assert not profile.floating_base and profile.base_pose == ()
    assert all(j.actuator.startswith("actuator#") for j in profile.joints)  # unnamed actuators


def test_unlimited_joints_take_ctrlrange_or_default_span(tmp_path):
    xml = tmp_path / "spans.xml"
    xml.write_text("""<mujoco><worldbody>
      <body name="a"><joint name="free_spin" type="hinge" limited="false"/><geom size="0.05"/>
        <body name="b" pos="0 0 0.1"><joint name="servoed" type="hinge" limited="false"/>
          <geom size="0.05"/>
          <body name="c" pos="0 0 0.1"><joint name="push" type="slide" limited="false"/><geom size="0.05"/>
          </body></body></body></worldbody>
      <actuator><motor joint="free_spin"/><position joint="servoed" ctrlrange="-0.5 0.7" kp="5"/>
        <position joint="push" ctrllimited="false" kp="5"/></actuator></mujoco>""")
    profile = Robot.load(xml).profile
    spin, servoed, push = (profile.joint(n) for n in ("free_spin", "servoed", "push"))
    assert (servoed.lower, servoed.upper, servoed.limit_source) == (-0.5, 0.7, "ctrlrange")
    assert (spin.lower, spin.upper, spin.limit_source) == (-math.pi, math.pi, "default-span")
    assert (push.lower, push.upper, push.limit_source) == (-0.1, 0.1, "default-span")
    assert any("free_spin" in w and "unlimited" in w for w in profile.warnings)
    assert not any("servoed" in w for w in profile.warnings)


def test_no_actuators_means_every_limited_hinge_or_slide(tmp_path):
    xml = tmp_path / "passive.xml"
    xml.write_text("""<mujoco><worldbody><body name="arm">
      <joint name="shoulder" type="hinge" range="-1 1"/><geom size="0.05"/>
      <body name="fore" pos="0 0 0.2"><joint name="roll" type="hinge"/><geom size="0.05"/>
        <body name="tool" pos="0 0 0.2"><joint name="ext" type="slide" range="0 0.1"/><geom size="0.05"/>
        </body></body></body></worldbody></mujoco>""")
    profile = Robot.load(xml).profile
    assert profile.joint_names == ("shoulder", "ext")
    assert [u.name for u in profile.uncommandable] == ["roll"]
    assert any("no actuators" in w for w in profile.warnings)


def test_chained_couplings_resolve_to_the_leader_and_satisfy_mujoco(tmp_path):
    """j1 = 0.1 + 2 j2, j2 = 0.05 + 3 j3: j1 = 0.2 + 6 j3, and MuJoCo's residuals vanish."""
    xml = tmp_path / "chain.xml"
    xml.write_text("""<mujoco><worldbody><body name="a">
      <joint name="j3" type="slide" range="-0.1 0.1"/><geom size="0.02"/>
      <body name="b" pos="0 0 0.1"><joint name="j2" type="slide" range="-1 1"/><geom size="0.02"/>
        <body name="c" pos="0 0 0.1"><joint name="j1" type="slide" range="-2 2"/><geom size="0.02"/>
        </body></body></body></worldbody>
      <equality><joint joint1="j1" joint2="j2" polycoef="0.1 2 0 0 0"/>
        <joint joint1="j2" joint2="j3" polycoef="0.05 3 0 0 0"/></equality>
      <actuator><position joint="j3" kp="10"/></actuator></mujoco>""")
    robot = Robot.load(xml)
    follows = {f.name: (f.leader, f.ratio, f.offset) for f in robot.profile.followers}
    assert follows["j2"] == ("j3", 3.0, 0.05)
    assert follows["j1"][0] == "j3"
    assert follows["j1"][1:] == (pytest.approx(6.0), pytest.approx(0.2))
    data = mujoco.MjData(robot.model)
    data.qpos[:] = robot.qpos({"j3": 0.07})
    mujoco.mj_forward(robot.model, data)
    assert np.abs(data.efc_pos[data.efc_type == int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)]).max() < 1e-9


def test_coupling_with_nonzero_reference_positions_satisfies_mujoco(tmp_path):
    """MuJoCo's joint equality is about qpos - qpos0 (joint ``ref``), not raw qpos."""
    xml = tmp_path / "ref.xml"
    xml.write_text("""<mujoco><worldbody><body name="a">
      <joint name="lead" type="slide" range="-1 1" ref="0.2"/><geom size="0.02"/>
      <body name="b" pos="0 0 0.1"><joint name="follow" type="slide" range="-3 3" ref="0.5"/>
        <geom size="0.02"/></body></body></worldbody>
      <equality><joint joint1="follow" joint2="lead" polycoef="0.1 2 0 0 0"/></equality>
      <actuator><position joint="lead" kp="10"/></actuator></mujoco>""")
    robot = Robot.load(xml)
    data = mujoco.MjData(robot.model)
    for value in (-0.3, 0.2, 0.6):
        data.qpos[:] = robot.qpos({"lead": value})
        mujoco.mj_forward(robot.model, data)
        rows = data.efc_type == int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)
        assert np.abs(data.efc_pos[rows]).max() < 1e-9, value


def test_analyze_raises_when_nothing_is_commandable():
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><freejoint/><geom size='0.1'/></body></worldbody></mujoco>")
    with pytest.raises(CrispError, match="no commandable joint"):
        analyze(model, robot="box", source="<string>")


@pytest.mark.parametrize("source", ROBOT_PARAMS)
def test_profile_json_round_trip(robots, source):
    profile = robots(source).profile
    again = RobotProfile.from_json(profile.to_json())
    assert again == profile
    assert json.loads(again.to_json()) == json.loads(profile.to_json())


@settings(max_examples=60, deadline=None)
@given(profiles())
def test_any_profile_survives_json(profile):
    assert RobotProfile.from_json(profile.to_json()) == profile


@settings(max_examples=100, deadline=None)
@given(joints())
def test_any_joint_survives_dict_and_json(joint):
    import attrs

    data = json.loads(json.dumps(attrs.asdict(joint)))
    assert Joint(**data) == joint
    low, mid, high = joint.samples(0.5)
    assert joint.lower <= low <= mid <= high <= joint.upper
    assert mid == joint.default


def test_joint_rejects_bad_limits_and_defaults():
    ok = dict(name="j", kind="hinge", unit="rad", lower=-1, upper=1, default=0, body="b",
              chain=("b",), actuator="a", group="arm")
    Joint(**ok)
    with pytest.raises(ValueError, match="lower limit"):
        Joint(**{**ok, "lower": 1, "upper": 1})
    with pytest.raises(ValueError, match="outside"):
        Joint(**{**ok, "default": 1.5})
    with pytest.raises(ValueError, match="finite"):
        Joint(**{**ok, "upper": float("inf")})
    with pytest.raises(ValueError):
        Joint(**{**ok, "kind": "ball"})


def test_zero_polycoef_ratio_pins_the_follower(tmp_path):
    """polycoef "0.3 0": MuJoCo holds the follower at 0.3, whatever its leader does."""
    xml = tmp_path / "pin.xml"
    xml.write_text("""<mujoco><worldbody><body name="a">
      <joint name="lead" type="slide" range="-1 1"/><geom size="0.02"/>
      <body name="b" pos="0 0 0.1"><joint name="pinned" type="slide" range="-1 1"/>
        <geom size="0.02"/></body></body></worldbody>
      <equality><joint joint1="pinned" joint2="lead" polycoef="0.3 0 0 0 0"/></equality>
      <actuator><position joint="lead" kp="10"/></actuator></mujoco>""")
    robot = Robot.load(xml)
    data = mujoco.MjData(robot.model)
    data.qpos[:] = robot.qpos({"lead": 0.5})
    mujoco.mj_forward(robot.model, data)
    assert qval(robot.model, data.qpos, "pinned") == pytest.approx(0.3)
    assert np.abs(data.efc_pos[data.efc_type == int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)]).max() < 1e-9
