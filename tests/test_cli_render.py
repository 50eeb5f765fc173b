"""`crisp render ROBOT PROGRAM.json`: the files it writes, its summary, its errors."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from crisp.cli import main
from crisp.motion import MotionProgram
from crisp.trajectory import Trajectory
from crisp.video import frame_times, read_video

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "programs"
WAVE = EXAMPLES / "tabletop_wave.json"


@pytest.fixture
def one_process(monkeypatch):
    """Render in this process (the pool path is covered by the subprocess run)."""
    import crisp.backends.parallel as parallel

    monkeypatch.setattr(parallel, "default_workers", lambda: 1)


def test_render_writes_everything_and_prints_a_summary(tmp_path, capsys, one_process):
    out = tmp_path / "out"
    code = main(["render", "tabletop", str(WAVE), "--out", str(out), "--size", "160x120",
                 "--fps", "10", "--gif"])
    stdout = capsys.readouterr().out
    assert code == 0
    for name in ("video.mp4", "video.gif", "keyframes.png", "trajectory.csv", "trajectory.json",
                 "safety.json", "playback.json", "visual_log.json"):
        assert (out / name).is_file(), name
    keyframes = sorted((out / "keyframes").glob("*.png"))
    assert len(keyframes) == 2 * 7  # 1 + 1 + 4 turning points + 1, full and zoom

    traj = Trajectory.from_json(out / "trajectory.json")
    with open(out / "trajectory.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["time", *traj.joint_names]
    assert len(rows) == len(traj) + 1
    assert float(rows[-1][0]) == pytest.approx(traj.duration)
    frames = read_video(out / "video.mp4")
    assert len(frames) == len(frame_times(traj.duration, 10))
    assert frames[0].shape == (120, 160, 3)
    safety = json.loads((out / "safety.json").read_text())
    assert safety["collisions"] == [] and len(safety["joints"]) == len(traj.joint_names)

    program = MotionProgram.load(WAVE)
    summary = (f"tabletop: 4 steps, {program.duration:.2f} s (+0.5 s hold),"
               " 7 keyframes {1: 1, 2: 1, 3: 4, 4: 1}")
    assert summary in stdout
    assert "self-collisions: none" in stdout
    assert f"wrote {out}/video.mp4" in stdout


def test_physics_flag(tmp_path, capsys, one_process):
    program = tmp_path / "turn.json"
    program.write_text(json.dumps({"robot": "tabletop", "action": "turn", "steps": [
        {"step": 1, "description": "turn", "start": 0, "end": 1, "targets": {"torso_yaw": 0.4}}]}))
    out = tmp_path / "out"
    assert main(["render", "tabletop", str(program), "--out", str(out), "--physics",
                 "--size", "64x48", "--fps", "5"]) == 0
    assert "physics tracking: worst" in capsys.readouterr().out
    report = json.loads((out / "playback.json").read_text())
    assert report["mode"] == "physics" and "torso_yaw" in report["max_tracking_error"]


def error_of(capsys, argv) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("crisp: error: ")
    return lines[0]


def _program(tmp_path, text: str) -> str:
    path = tmp_path / "program.json"
    path.write_text(text)
    return str(path)


def test_malformed_json_names_line_and_column(tmp_path, capsys):
    path = _program(tmp_path, '{"steps": [\n  {"step": 1,, "start": 0}\n]}')
    line = error_of(capsys, ["render", "tabletop", path, "--out", str(tmp_path / "o")])
    assert "invalid JSON at line 2, column" in line and "program.json" in line


def test_unknown_joint_names_the_known_ones(tmp_path, capsys):
    path = _program(tmp_path, json.dumps({"steps": [
        {"step": 1, "description": "x", "start": 0, "end": 1, "targets": {"left_elbw": 0.1}}]}))
    line = error_of(capsys, ["render", "tabletop", path, "--out", str(tmp_path / "o")])
    assert "'left_elbw'" in line and "left_elbow" in line and "known joints" in line
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_impossible_timings(tmp_path, capsys):
    path = _program(tmp_path, json.dumps({"steps": [
        {"step": 1, "description": "x", "start": 2, "end": 1, "targets": {"torso_yaw": 0.1}}]}))
    line = error_of(capsys, ["render", "tabletop", path])
    assert "step 1 ends (1" in line and "before it starts (2" in line
    path = _program(tmp_path, json.dumps({"steps": [
        {"step": 1, "description": "x", "start": 0, "end": 2, "targets": {"torso_yaw": 0.1}},
        {"step": 2, "description": "y", "start": 1, "end": 3, "targets": {"torso_yaw": 0.0}}]}))
    assert "must not overlap" in error_of(capsys, ["render", "tabletop", path])


def test_empty_program(tmp_path, capsys):
    path = _program(tmp_path, '{"robot": "tabletop", "steps": []}')
    assert "has no steps" in error_of(capsys, ["render", "tabletop", path])


def test_unwritable_out(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    line = error_of(capsys, ["render", "tabletop", str(WAVE), "--out", str(blocker / "sub")])
    assert "not writable" in line and "--out" in line


def test_missing_program_file_and_unknown_robot(tmp_path, capsys):
    assert "cannot read it" in error_of(capsys, ["render", "tabletop", str(tmp_path / "nope.json")])
    assert "tabletp" in error_of(capsys, ["render", "tabletp", str(WAVE)])


def test_console_script_end_to_end(tmp_path):
    """The installed `crisp` script, default workers (the render pool)."""
    exe = shutil.which("crisp") or str(Path(sys.executable).with_name("crisp"))
    out = tmp_path / "out"
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    run = subprocess.run([exe, "render", "tabletop", str(WAVE), "--out", str(out),
                          "--size", "96x72", "--fps", "10"],
                         capture_output=True, text=True, timeout=120, env=env)
    assert run.returncode == 0, run.stderr
    assert "7 keyframes" in run.stdout and "self-collisions: none" in run.stdout
    assert (out / "video.mp4").stat().st_size > 1000
    assert (out / "keyframes.png").is_file()
    bad = subprocess.run([exe, "render", "tabletop", str(tmp_path / "missing.json")],
                         capture_output=True, text=True, timeout=60, env=env)
    assert bad.returncode == 2 and bad.stderr.startswith("crisp: error: ")
