"""Safety report: self-collisions with body names, peak speed vs min-jerk, time at a limit."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from crisp.backends.mujoco import MujocoSimulator
from crisp.backends.simulator import Playback
from crisp.motion import MotionProgram, StepMotion
from crisp.safety import safety_report
from crisp.trajectory import program_to_trajectory

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "programs"


def kinematic(robot, traj) -> Playback:
    """What MujocoSimulator.play does kinematically (tests/test_playback.py checks that),
    without fitting the G1's observer camera, which takes seconds."""
    qpos = [robot.qpos(dict(zip(traj.joint_names, row, strict=True))) for row in traj.values]
    return Playback(times=traj.times, qpos=np.array(qpos), mode="kinematic")


def report_of(robot, program, rate_hz=30.0):
    traj = program_to_trajectory(program, robot.profile, rate_hz=rate_hz)
    return traj, safety_report(robot, traj, kinematic(robot, traj))


@pytest.mark.menagerie
def test_arm_swung_across_the_torso_is_flagged(robots):
    program = MotionProgram((StepMotion(1, 0.0, 1.0, {
        "right_shoulder_pitch_joint": -1.2, "right_shoulder_roll_joint": 0.5,
        "right_shoulder_yaw_joint": 1.2, "right_elbow_joint": 0.0,
    }, description="swing the right arm across the chest"),))
    _, report = report_of(robots("unitree_g1"), program)
    assert report.self_colliding
    pairs = {frozenset((c.body1, c.body2)) for c in report.collisions}
    assert frozenset(("torso_link", "right_wrist_roll_link")) in pairs
    right_arm = {b for p in pairs for b in p if b.startswith("right_") and "hip" not in b}
    assert {"right_elbow_link", "right_wrist_pitch_link"} <= right_arm
    for c in report.collisions:
        assert "torso_link" in (c.body1, c.body2) or "left_shoulder" in c.body1 + c.body2
        assert 0.0 < c.start <= c.end and c.max_depth > 1e-3
    # the arm is across the chest from some point of the swing to the end of the hold
    assert max(c.end for c in report.collisions) == pytest.approx(1.5)
    assert min(c.start for c in report.collisions) > 0.3
    json.loads(json.dumps(report.to_dict()))
    assert report.samples_checked == 46


@pytest.mark.menagerie
def test_g1_wave_example_is_not_flagged(robots):
    program = MotionProgram.load(EXAMPLES / "g1_wave.json")
    _, report = report_of(robots("unitree_g1"), program)
    assert not report.self_colliding, report.collisions
    assert report.samples_checked > 100


def test_peak_speed_matches_min_jerk(robots, tmp_path):
    robot = robots("tabletop")
    delta, duration = 0.8, 2.0
    program = MotionProgram((StepMotion(1, 0.0, duration, {"torso_yaw": delta}, description="turn"),))
    traj = program_to_trajectory(program, robot.profile)
    with MujocoSimulator(robot, size=(160, 120), workers=1) as sim:
        report = safety_report(robot, traj, sim.play(traj))
    figures = {j.joint: j for j in report.joints}
    assert set(figures) == set(traj.joint_names)
    assert figures["torso_yaw"].peak_speed == pytest.approx(1.875 * delta / duration, rel=0.02)
    # min-jerk jerk peaks at the start and end: 60 * delta / T^3
    assert figures["torso_yaw"].peak_jerk == pytest.approx(60 * delta / duration**3, rel=0.15)
    assert figures["head_pan"].peak_speed == 0.0 and figures["head_pan"].peak_jerk == 0.0
    assert not report.self_colliding
    report.save(tmp_path / "safety.json")
    assert json.loads((tmp_path / "safety.json").read_text())["joints"][0]["joint"] == "torso_yaw"


def test_time_at_limit(robots):
    robot = robots("tabletop")
    upper = robot.profile.joint("left_elbow").upper
    program = MotionProgram((
        StepMotion(1, 0.0, 1.0, {"left_elbow": upper}, description="straighten the elbow fully"),
        StepMotion(2, 1.0, 2.0, {"head_pan": 0.5}, description="look aside, elbow held"),
    ))
    traj = program_to_trajectory(program, robot.profile)  # + 0.5 s hold: 2.5 s
    with MujocoSimulator(robot, size=(160, 120), workers=1) as sim:
        report = safety_report(robot, traj, sim.play(traj))
    figures = {j.joint: j for j in report.joints}
    # within 1e-3 rad of the limit from u ~ 0.93 of step 1 (min-jerk) until the end
    assert figures["left_elbow"].time_at_limit == pytest.approx(2.5 - 0.93, abs=0.05)
    assert figures["head_pan"].time_at_limit == 0.0
    assert sum(j.time_at_limit for j in report.joints) == figures["left_elbow"].time_at_limit
