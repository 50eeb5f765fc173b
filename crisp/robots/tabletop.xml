<!-- crisp's own table-top social robot: primitives only (no meshes), original to this project.
     Faces +x (REP-103: x forward). Torso yaw, head pan/tilt, two 4-DOF arms
     (shoulder pitch/roll, elbow, wrist), each driven by a position actuator. -->
<mujoco model="crisp_tabletop">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81"/>

  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
    <global offwidth="1280" offheight="960"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.62 0.72 0.82" rgb2="0.95 0.96 0.97"
             width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.80" rgb2="0.74 0.74 0.72"
             width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="6 6" reflectance="0.05"/>
    <material name="shell" rgba="0.93 0.93 0.95 1"/>
    <material name="accent" rgba="0.20 0.45 0.80 1"/>
    <material name="dark" rgba="0.15 0.15 0.18 1"/>
    <material name="eye" rgba="0.05 0.05 0.05 1"/>
    <material name="hand" rgba="0.95 0.60 0.25 1"/>
  </asset>

  <default>
    <joint damping="0.5" armature="0.01"/>
    <geom contype="1" conaffinity="1" friction="0.8 0.02 0.01"/>
    <position kp="30" dampratio="1"/>
  </default>

  <worldbody>
    <light name="key" pos="1.5 -1.0 2.5" dir="-0.5 0.35 -1" diffuse="0.7 0.7 0.7" castshadow="true"/>
    <geom name="floor" type="plane" size="3 3 0.05" material="floor"/>
    <body name="base" pos="0 0 0">
      <geom name="pedestal" type="cylinder" size="0.16 0.05" pos="0 0 0.05" material="dark"/>
      <body name="torso" pos="0 0 0.10">
        <joint name="torso_yaw" type="hinge" axis="0 0 1" range="-1.57 1.57"/>
        <geom name="torso_shell" type="capsule" size="0.11 0.14" pos="0 0 0.22" material="shell"/>
        <geom name="chest_light" type="box" size="0.01 0.05 0.03" pos="0.105 0 0.28" material="accent"/>
        <body name="neck" pos="0 0 0.48">
          <joint name="head_pan" type="hinge" axis="0 0 1" range="-1.4 1.4"/>
          <geom name="neck_link" type="cylinder" size="0.03 0.03" pos="0 0 0.02" material="dark"/>
          <body name="head" pos="0 0 0.06">
            <joint name="head_tilt" type="hinge" axis="0 1 0" range="-0.6 0.5"/>
            <geom name="skull" type="ellipsoid" size="0.10 0.12 0.09" pos="0.01 0 0.08" material="shell"/>
            <geom name="face" type="box" size="0.012 0.085 0.05" pos="0.10 0 0.08" material="dark"/>
            <geom name="eye_left" type="sphere" size="0.018" pos="0.112 0.035 0.09" material="accent" contype="0" conaffinity="0"/>
            <geom name="eye_right" type="sphere" size="0.018" pos="0.112 -0.035 0.09" material="accent" contype="0" conaffinity="0"/>
          </body>
        </body>
        <body name="left_upper_arm" pos="0 0.16 0.38">
          <joint name="left_shoulder_pitch" type="hinge" axis="0 1 0" range="-3.0 1.0"/>
          <joint name="left_shoulder_roll" type="hinge" axis="1 0 0" range="-0.2 1.6"/>
          <geom name="left_shoulder" type="sphere" size="0.045" material="accent"/>
          <geom name="left_upper_arm_link" type="capsule" fromto="0 0 0 0 0 -0.16" size="0.035" material="shell"/>
          <body name="left_forearm" pos="0 0 -0.16">
            <joint name="left_elbow" type="hinge" axis="0 1 0" range="-2.2 0"/>
            <geom name="left_forearm_link" type="capsule" fromto="0 0 0 0 0 -0.14" size="0.03" material="shell"/>
            <body name="left_hand" pos="0 0 -0.15">
              <joint name="left_wrist" type="hinge" axis="1 0 0" range="-1.2 1.2"/>
              <geom name="left_palm" type="box" size="0.012 0.045 0.05" pos="0 0 -0.04" material="hand"/>
            </body>
          </body>
        </body>
        <body name="right_upper_arm" pos="0 -0.16 0.38">
          <joint name="right_shoulder_pitch" type="hinge" axis="0 1 0" range="-3.0 1.0"/>
          <joint name="right_shoulder_roll" type="hinge" axis="1 0 0" range="-1.6 0.2"/>
          <geom name="right_shoulder" type="sphere" size="0.045" material="accent"/>
          <geom name="right_upper_arm_link" type="capsule" fromto="0 0 0 0 0 -0.16" size="0.035" material="shell"/>
          <body name="right_forearm" pos="0 0 -0.16">
            <joint name="right_elbow" type="hinge" axis="0 1 0" range="-2.2 0"/>
            <geom name="right_forearm_link" type="capsule" fromto="0 0 0 0 0 -0.14" size="0.03" material="shell"/>
            <body name="right_hand" pos="0 0 -0.15">
              <joint name="right_wrist" type="hinge" axis="1 0 0" range="-1.2 1.2"/>
              <geom name="right_palm" type="box" size="0.012 0.045 0.05" pos="0 0 -0.04" material="hand"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="torso" body2="left_upper_arm"/>
    <exclude body1="torso" body2="right_upper_arm"/>
    <exclude body1="base" body2="torso"/>
  </contact>

  <actuator>
    <position name="torso_yaw" joint="torso_yaw"/>
    <position name="head_pan" joint="head_pan" kp="10"/>
    <position name="head_tilt" joint="head_tilt" kp="40"/>
    <position name="left_shoulder_pitch" joint="left_shoulder_pitch"/>
    <position name="left_shoulder_roll" joint="left_shoulder_roll"/>
    <position name="left_elbow" joint="left_elbow" kp="20"/>
    <position name="left_wrist" joint="left_wrist" kp="15"/>
    <position name="right_shoulder_pitch" joint="right_shoulder_pitch"/>
    <position name="right_shoulder_roll" joint="right_shoulder_roll"/>
    <position name="right_elbow" joint="right_elbow" kp="20"/>
    <position name="right_wrist" joint="right_wrist" kp="15"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0 0.1 0.15 -0.3 0 0.1 -0.15 -0.3 0"/>
  </keyframe>
</mujoco>
