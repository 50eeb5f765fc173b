"""Robot.load from every kind of source, Robot.qpos, and the documented load errors."""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np
import pytest
from conftest import DUCK, MENAGERIE

from crisp.errors import CrispError, RobotLoadError, UnknownNameError
from crisp.robot import Robot, builtin_path, known_robot_names

PRIMITIVE_URDF = """<robot name="prim">
  <link name="base"><inertial><mass value="1"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <link name="upper_arm"><inertial><mass value="0.5"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.03" length="0.3"/></geometry>
    </collision></link>
  <link name="forearm"><inertial><mass value="0.3"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.1"/><geometry><box size="0.04 0.04 0.2"/></geometry></collision></link>
  <link name="tip"><inertial><mass value="0.1"/>
      <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><sphere radius="0.02"/></geometry></collision></link>
  <joint name="shoulder_pitch" type="revolute"><parent link="base"/><child link="upper_arm"/>
    <origin xyz="0 0 0.05"/><axis xyz="0 1 0"/><limit lower="-1.5" upper="1.0" effort="1" velocity="1"/>
  </joint>
  <joint name="elbow" type="revolute"><parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="0" upper="2.0" effort="1" velocity="1"/>
  </joint>
  <joint name="spin" type="continuous"><parent link="forearm"/><child link="tip"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/></joint>
</robot>
"""

MESH_URDF = """<robot name="meshy">
  <link name="base"><collision><geometry><mesh filename="missing_part.stl"/></geometry></collision>
  </link>
  <link name="arm"><collision><geometry><box size="0.1 0.1 0.3"/></geometry></collision></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""

BAD_XML = """<mujoco>
  <worldbody>
    <body name="a">
      <joint name="j" type="hinge" range="0 1"/>
      <geom type="sphere" size="0.1" bogus="1"/>
    </body>
  </worldbody>
</mujoco>
"""

NO_JOINT_XML = """<mujoco><worldbody><geom type="plane" size="1 1 0.1"/>
  <body name="box" pos="0 0 0.2"><freejoint/><geom type="box" size="0.1 0.1 0.1"/></body>
</worldbody></mujoco>
"""


def test_builtin_tabletop(robots):
    robot = robots("tabletop")
    assert robot.name == "tabletop"
    assert robot.path == builtin_path("tabletop") and robot.path.is_file()
    model = mujoco.MjModel.from_xml_path(str(robot.path))
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
    assert list(robot.profile.joint_names) == names  # 11 actuated hinges, all of J
    assert not robot.profile.floating_base


def test_load_an_mjmodel(robots):
    tabletop = robots("tabletop")
    model = mujoco.MjModel.from_xml_path(str(builtin_path("tabletop")))
    robot = Robot.load(model, name="my_bot")
    assert robot.model is model and robot.path is None
    assert robot.name == "my_bot" == robot.profile.robot
    assert robot.profile.source == "<MjModel>"
    assert robot.profile.joints == tabletop.profile.joints
    assert Robot.load(model).name == "model"
    assert Robot.load(robot) is robot


def test_name_override_and_pathlike(tmp_path):
    xml = tmp_path / "arm.xml"
    xml.write_text(builtin_path("tabletop").read_text())
    robot = Robot.load(xml, name="renamed")
    assert robot.name == "renamed" and robot.path == xml
    assert Robot.load(str(xml)).name == "arm"


def test_keyframe_option(robots):
    tabletop = robots("tabletop")
    assert tabletop.profile.keyframe == "home"
    model = tabletop.model
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    adr = model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "left_elbow")]
    assert tabletop.profile.defaults["left_elbow"] == pytest.approx(model.key_qpos[key, adr]) != 0
    explicit = Robot.load("tabletop", keyframe="home")
    assert explicit.profile.defaults == tabletop.profile.defaults
    with pytest.raises(UnknownNameError) as err:
        Robot.load("tabletop", keyframe="wave")
    assert "'wave'" in str(err.value) and "known: home" in str(err.value)


def test_keyframe_option_on_a_model_without_keyframes():
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><joint name='j' range='-1 1'/><geom size='0.1'/></body>"
        "</worldbody></mujoco>")
    with pytest.raises(UnknownNameError, match="no keyframes"):
        Robot.load(model, keyframe="home")


def test_qpos_applies_values_clips_and_keeps_the_rest(robots):
    robot = robots("tabletop")
    model = robot.model

    def at(q, name):
        return q[model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)]]

    q = robot.qpos({"head_pan": 0.7, "left_elbow": -99.0})
    assert q.shape == (model.nq,)
    assert at(q, "head_pan") == pytest.approx(0.7)
    assert at(q, "left_elbow") == pytest.approx(-2.2)  # clipped to the lower limit
    assert at(q, "right_elbow") == pytest.approx(robot.profile.defaults["right_elbow"])
    assert np.array_equal(robot.qpos(), robot.qpos({}))


def test_urdf_with_primitives_loads_with_its_joints(tmp_path):
    urdf = tmp_path / "prim.urdf"
    urdf.write_text(PRIMITIVE_URDF)
    robot = Robot.load(urdf)
    profile = robot.profile
    assert robot.name == "prim"
    assert profile.joint_names == ("shoulder_pitch", "elbow")
    assert (profile.joint("shoulder_pitch").lower, profile.joint("shoulder_pitch").upper) == (-1.5, 1.0)
    assert (profile.joint("elbow").lower, profile.joint("elbow").upper) == (0.0, 2.0)
    assert [u.name for u in profile.uncommandable] == ["spin"]  # continuous: unlimited, unactuated


def test_urdf_with_missing_meshes(tmp_path):
    urdf = tmp_path / "meshy.urdf"
    urdf.write_text(MESH_URDF)
    with pytest.raises(RobotLoadError) as err:
        Robot.load(urdf)
    text = str(err.value)
    assert "missing_part.stl" in text and "meshdir" in text and str(urdf) in text


def test_missing_file():
    with pytest.raises(RobotLoadError, match="does not exist"):
        Robot.load("/nonexistent/robot.xml")
    with pytest.raises(RobotLoadError, match="does not exist"):
        Robot.load("no_such_robot.xml")  # looks like a path by its suffix


def test_xml_the_compiler_rejects(tmp_path):
    xml = tmp_path / "bad.xml"
    xml.write_text(BAD_XML)
    with pytest.raises(RobotLoadError) as err:
        Robot.load(xml)
    text = str(err.value)
    assert "bogus" in text and "line 5" in text and "\n" not in text


def test_model_with_no_commandable_joint(tmp_path):
    xml = tmp_path / "box.xml"
    xml.write_text(NO_JOINT_XML)
    with pytest.raises(CrispError, match="no commandable joint"):
        Robot.load(xml)


def test_folder_with_several_files_and_no_scene(tmp_path):
    (tmp_path / "a.xml").write_text(NO_JOINT_XML)
    (tmp_path / "b.xml").write_text(NO_JOINT_XML)
    with pytest.raises(RobotLoadError, match="a.xml, b.xml"):
        Robot.load(tmp_path)


def test_floor_on_a_static_body_is_found(tmp_path):
    """A floating robot rests on a floor plane placed inside a static <body> (as the duck's)."""
    xml = tmp_path / "floor_body.xml"
    xml.write_text("""<mujoco><worldbody>
      <body name="floor" pos="0 0 0.3"><geom type="plane" size="1 1 0.1"/></body>
      <body name="bot" pos="0 0 2"><freejoint/><geom type="box" size="0.1 0.1 0.1"/>
        <body name="arm" pos="0 0 0.2"><joint name="j" range="-1 1"/><geom size="0.05"/></body>
      </body></worldbody><actuator><position joint="j"/></actuator></mujoco>""")
    robot = Robot.load(xml)
    data = mujoco.MjData(robot.model)
    data.qpos[:] = robot.qpos()
    mujoco.mj_kinematics(robot.model, data)
    box = mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_BODY, "bot")
    assert data.xpos[box][2] == pytest.approx(0.4, abs=1e-6)  # box bottom on the floor at 0.3


def test_unknown_name_lists_close_matches():
    with pytest.raises(UnknownNameError) as err:
        Robot.load("unitre_g1")
    text = str(err.value)
    assert "'unitre_g1'" in text and "did you mean" in text and "unitree_g1" in text
    assert "crisp robots" in text


def test_known_robot_names():
    rows = dict(known_robot_names())
    assert rows["tabletop"] == "built-in"
    assert "unitree_g1" in rows
    if DUCK.is_dir():
        assert rows["open_duck_mini_v2"].startswith("by path")


@pytest.mark.menagerie
def test_menagerie_name_loads_the_default_scene(robots):
    robot = robots("unitree_g1")
    assert robot.name == "unitree_g1"
    assert robot.path == Path(os.environ["MENAGERIE_ROOT"]) / "unitree_g1" / "scene.xml"
    assert robot.model.nq == 36 and robot.model.nu == 29


@pytest.mark.menagerie
def test_duck_by_folder_and_by_name(robots):
    by_folder = robots(str(DUCK))
    assert by_folder.name == "open_duck_mini_v2"
    assert by_folder.path.name == "scene_flat_terrain.xml"
    by_name = Robot.load("open_duck_mini_v2")  # not in the registry: found under MENAGERIE_ROOT
    assert by_name.path == MENAGERIE / "open_duck_mini_v2" / "scene_flat_terrain.xml"
    assert by_name.profile.joints == by_folder.profile.joints
