"""Critics: the kinematic critic's verdicts, and the pipeline's critic slot."""

import json

import attrs
import pytest
from pipeline_scripts import CONFIG, SCENARIO, scripted

from crisp import (
    Behavior,
    Critic,
    Critique,
    KinematicCritic,
    MotionProgram,
    Pipeline,
    StepMotion,
)
from crisp.backends.mujoco import MujocoSimulator
from crisp.critics import Evaluation
from crisp.motion import Plan, Step
from crisp.safety import safety_report
from crisp.trajectory import program_to_trajectory


def evaluate(robot, program, critic=None):
    program = program.validate(robot.profile)
    plan = Plan("test", tuple(Step(s.step, s.description or f"step {s.step}", s.start, s.end)
                              for s in program.steps))
    traj = program_to_trajectory(program, robot.profile)
    with MujocoSimulator(robot, size=(64, 48), workers=1) as sim:
        playback = sim.play(traj)
    report = safety_report(robot, traj, playback)
    return (critic or KinematicCritic()).evaluate(
        Evaluation("test", robot.profile, plan, program, traj, None, report))


def test_a_calm_wave_is_appropriate(robots):
    robot = robots("tabletop")
    verdict = evaluate(robot, MotionProgram.load("examples/programs/tabletop_wave.json"))
    assert verdict.appropriate and verdict.step is None and verdict.proposals == ()


@pytest.mark.menagerie
def test_an_arm_through_the_torso_is_flagged_at_its_step(robots):
    robot = robots("unitree_g1")
    program = MotionProgram((
        StepMotion(1, 0.0, 1.0, {"waist_yaw_joint": 0.2}),
        StepMotion(2, 1.0, 2.5, {"right_shoulder_roll_joint": 1.5, "right_elbow_joint": 0.0}),
    ))
    verdict = evaluate(robot, program)
    assert not verdict.appropriate
    assert verdict.step == 2  # the earliest step where a problem starts
    assert "torso_link" in verdict.critique
    assert {p.joint for p in verdict.proposals} <= {"right_shoulder_roll_joint",
                                                    "right_elbow_joint"}
    assert all(p.action == "adjust" for p in verdict.proposals)


def test_too_fast_a_move_is_flagged(robots):
    robot = robots("tabletop")
    program = MotionProgram((StepMotion(1, 0.0, 0.3, {"head_pan": 1.3}),))
    verdict = evaluate(robot, program, KinematicCritic(max_speed=3.0))
    assert not verdict.appropriate and verdict.step == 1
    assert "head_pan moves at" in verdict.critique
    assert [p.joint for p in verdict.proposals] == ["head_pan"]


def test_the_pipeline_runs_its_critic_and_keeps_the_verdict(tmp_path):
    class Strict(Critic):
        name = "strict"

        def evaluate(self, evaluation):
            first = evaluation.plan.steps[0]
            return Critique(self.name, appropriate=False, critique="too stiff", step=first.index)

    pipeline = attrs.evolve(Pipeline.from_client(scripted(), config=CONFIG), critic=Strict())
    behavior = pipeline.run("tabletop", SCENARIO, tmp_path / "run")
    saved = json.loads((tmp_path / "run" / "critique.json").read_text())
    assert saved["critic"] == "strict" and saved["step"] == 1 and not saved["appropriate"]
    assert behavior.critique == Behavior.load(tmp_path / "run").critique
    assert "evaluator" in json.loads((tmp_path / "run" / "run.json").read_text())["stage_seconds"]
