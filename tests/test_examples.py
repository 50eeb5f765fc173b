"""Every example program validates against its robot, unclipped, as the README describes."""

from __future__ import annotations

from pathlib import Path

import pytest

from crisp.motion import MotionProgram
from crisp.trajectory import program_to_trajectory

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "programs"
PROGRAMS = sorted(EXAMPLES.glob("*.json"))


def _param(path: Path):
    robot = MotionProgram.load(path).robot
    marks = () if robot == "tabletop" else (pytest.mark.menagerie,)
    return pytest.param(path, id=path.stem, marks=marks)


def test_there_is_one_program_per_paper_robot():
    robots = {MotionProgram.load(p).robot for p in PROGRAMS}
    assert robots >= {"unitree_g1", "google_robot", "hello_robot_stretch_3", "pal_tiago",
                      "open_duck_mini_v2", "tabletop"}
    readme = (EXAMPLES / "README.md").read_text()
    assert all(p.name in readme for p in PROGRAMS)


@pytest.mark.parametrize("path", [_param(p) for p in PROGRAMS])
def test_example_validates_against_its_robot(path, robots):
    program = MotionProgram.load(path)
    robot = robots(program.robot)
    valid = program.validate(robot.profile)
    assert valid.clipped == (), [c.describe() for c in valid.clipped]
    assert 3 <= len(valid.steps) <= 6
    assert any(s.oscillations for s in valid.steps)
    assert all(s.description for s in valid.steps) and program.action
    assert 2.0 <= valid.duration <= 10.0
    for s in valid.steps:
        assert s.duration >= 0.5, f"step {s.step} is too quick to be realistic"
    traj = program_to_trajectory(valid, robot.profile, rate_hz=20)
    assert len(traj) > 20
