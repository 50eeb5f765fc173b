"""Playback: kinematic poses are exactly the trajectory's, physics tracks it with a report."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from crisp.backends.mujoco import MujocoSimulator
from crisp.errors import ProgramError
from crisp.motion import MotionProgram, Oscillation, StepMotion
from crisp.trajectory import program_to_trajectory

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "programs"
SIZE = (160, 120)


@pytest.fixture(scope="module")
def stretch_sim(robots):
    """One Stretch simulator for the module (its observer framing takes seconds to fit)."""
    with MujocoSimulator(robots("hello_robot_stretch_3"), size=SIZE, workers=1) as sim:
        yield sim


def qpos_of(model, qpos: np.ndarray, joint: str) -> np.ndarray:
    """Column of ``joint`` in a (N, nq) array of states, by jnt_qposadr."""
    return qpos[:, int(model.jnt_qposadr[model.joint(joint).id])]


def free_joint_slices(model) -> dict[str, slice]:
    """{body: its free joint's 7 qpos entries} (robot base and loose scene objects)."""
    out = {}
    for j in range(model.njnt):
        if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE):
            adr = int(model.jnt_qposadr[j])
            out[model.body(int(model.jnt_bodyid[j])).name] = slice(adr, adr + 7)
    return out


def test_kinematic_playback_sets_the_trajectory_into_qpos(robots):
    robot = robots("tabletop")
    program = MotionProgram.load(EXAMPLES / "tabletop_wave.json")
    traj = program_to_trajectory(program, robot.profile)
    with MujocoSimulator(robot, size=SIZE, workers=1) as sim:
        pb = sim.play(traj)
    assert pb.mode == "kinematic"
    assert pb.qpos.shape == (len(traj), robot.model.nq)
    np.testing.assert_array_equal(pb.times, traj.times)
    for k, name in enumerate(traj.joint_names):
        np.testing.assert_array_equal(qpos_of(robot.model, pb.qpos, name), traj.values[:, k],
                                      err_msg=name)
    # the wave really moves the wrist, and nothing outside J changes
    assert np.ptp(qpos_of(robot.model, pb.qpos, "left_wrist")) > 1.0
    assert not pb.tracking_error
    json.dumps(pb.report())


@pytest.mark.menagerie
def test_stretch_couplings_and_floating_base(stretch_sim):
    """Telescoping arm l0..l2 follow l3, fingers = 10 x gripper slide, base never moves."""
    robot = stretch_sim.robot
    program = MotionProgram.load(EXAMPLES / "stretch_greet.json")
    traj = program_to_trajectory(program, robot.profile, rate_hz=30)
    pb = stretch_sim.play(traj)
    model = robot.model
    for k, name in enumerate(traj.joint_names):
        np.testing.assert_array_equal(qpos_of(model, pb.qpos, name), traj.values[:, k],
                                      err_msg=name)
    l3 = qpos_of(model, pb.qpos, "joint_arm_l3")
    assert np.ptp(l3) > 0.05  # the program extends the arm
    for follower in ("joint_arm_l0", "joint_arm_l1", "joint_arm_l2"):
        np.testing.assert_allclose(qpos_of(model, pb.qpos, follower), l3, atol=1e-12,
                                   err_msg=follower)
    slide = qpos_of(model, pb.qpos, "joint_gripper_slide")
    assert slide.max() > 0.02
    for finger in ("joint_gripper_finger_left_open", "joint_gripper_finger_right_open"):
        np.testing.assert_allclose(qpos_of(model, pb.qpos, finger), 10.0 * slide, atol=1e-12)
    bases = free_joint_slices(model)
    robot_base = bases[robot.profile.base_body]  # Stretch's free joint is unnamed
    for body, s in bases.items():
        np.testing.assert_array_equal(pb.qpos[:, s], np.tile(pb.qpos[0, s], (len(pb.qpos), 1)),
                                      err_msg=body)
    np.testing.assert_array_equal(pb.qpos[0, robot_base], robot.qpos()[robot_base])


def _slow_move(joint: str, delta: float, duration: float = 3.0) -> MotionProgram:
    return MotionProgram((StepMotion(1, 0.0, duration, {joint: delta}, description="slow move"),))


def test_physics_playback_tracks_with_a_report_tabletop(robots):
    robot = robots("tabletop")
    program = MotionProgram((
        StepMotion(1, 0.0, 2.0, {"torso_yaw": 0.4, "left_shoulder_pitch": -0.6}, description="turn"),
        StepMotion(2, 2.0, 3.0, {}, (Oscillation("left_wrist", 0.3, cycles=1),), description="wave"),
    ))
    traj = program_to_trajectory(program, robot.profile)
    with MujocoSimulator(robot, size=SIZE, workers=1) as sim:
        pb = sim.play(traj, physics=True)
    assert pb.mode == "physics"
    assert set(pb.tracking_error) == set(traj.joint_names) == set(pb.mean_tracking_error)
    for name in traj.joint_names:
        assert 0.0 <= pb.mean_tracking_error[name] <= pb.tracking_error[name], name
    # a slow move of a stiff joint lags little; physics is not just the kinematic copy
    assert 1e-4 < pb.tracking_error["torso_yaw"] < 0.1
    col = traj.column("torso_yaw")
    actual = qpos_of(robot.model, pb.qpos, "torso_yaw")
    assert abs(actual[-1] - traj.values[-1, col]) < 0.02  # settled after the final hold
    report = json.loads(json.dumps(pb.report()))
    assert report["mode"] == "physics" and report["samples"] == len(traj)
    assert report["worst_joint"] in traj.joint_names
    assert report["worst_error"] == pytest.approx(max(pb.tracking_error.values()))


@pytest.mark.menagerie
def test_physics_playback_google_robot(robots):
    robot = robots("google_robot")
    traj = program_to_trajectory(_slow_move("joint_torso", 0.3), robot.profile)
    with MujocoSimulator(robot, size=SIZE, workers=1) as sim:
        pb = sim.play(traj, physics=True)
    err = pb.tracking_error["joint_torso"]
    assert 1e-4 < err < 0.1  # kp=40: lags a little behind a 0.3 rad / 3 s move
    assert pb.mean_tracking_error["joint_torso"] < err
    json.dumps(pb.report())


@pytest.mark.menagerie
def test_physics_playback_refuses_a_floating_base(stretch_sim):
    robot = stretch_sim.robot
    traj = program_to_trajectory(_slow_move("joint_lift", 0.8, 1.0), robot.profile, rate_hz=20)
    with pytest.raises(ProgramError) as info:
        stretch_sim.play(traj, physics=True)
    assert stretch_sim.play(traj).mode == "kinematic"  # the default still works
    message = str(info.value)
    assert "floating base" in message and "kinematic" in message
    assert "hello_robot_stretch_3" in message
