"""`crisp robots` and `crisp inspect`: outputs on success, one-line errors and exit 2 on failure."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from test_robot import BAD_XML, MESH_URDF, NO_JOINT_XML

import crisp.inspect_cmd
from crisp.cli import main
from crisp.errors import RenderError
from crisp.profile import RobotProfile

SIZE = ["--size", "96x72"]


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def error_line(err: str) -> str:
    """The CLI's error: exactly one line, ``crisp: error: ...`` (a progress bar may precede it)."""
    lines = [line for line in err.splitlines() if line.startswith("crisp: error: ")]
    assert len(lines) == 1, err
    return lines[0]


@pytest.fixture
def stale_out(tmp_path):
    """An output folder holding a robot.json from an earlier run."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "robot.json").write_text('{"robot": "stale"}')
    return out


def test_robots_lists_builtin_and_menagerie(capsys):
    code, out, _ = run(capsys, "robots")
    assert code == 0
    rows = dict(line.split(None, 1) for line in out.splitlines())
    assert rows["tabletop"].strip() == "built-in"
    assert "unitree_g1" in rows and "hello_robot_stretch_3" in rows


def test_inspect_tabletop_writes_a_complete_folder(capsys, tmp_path, robots):
    out = tmp_path / "tt"
    code, stdout, _ = run(capsys, "inspect", "tabletop", "--out", str(out), *SIZE)
    assert code == 0
    profile = RobotProfile.from_json((out / "robot.json").read_text())
    assert profile == robots("tabletop").profile
    assert (out / "morphology.txt").read_text().strip() == profile.morphology
    assert sorted(p.name for p in (out / "joints").iterdir()) == sorted(
        f"{n}.png" for n in profile.joint_names)
    assert (out / "overview.png").stat().st_size > 1000
    assert "left_shoulder_pitch" in stdout and "Each arm has 4-DOF" in stdout
    assert f"11 images in {out}/joints/" in stdout
    from crisp.fileio import read_png

    assert read_png(out / "joints" / "head_pan.png").shape == (30 + 26 + 2 * 72, 3 * 96 + 8, 3)


def test_inspect_keyframe_option(capsys, tmp_path, monkeypatch):
    real = crisp.inspect_cmd.build_visual_dictionary
    monkeypatch.setattr(crisp.inspect_cmd, "build_visual_dictionary",
                        lambda *a, **k: real(*a, **{**k, "workers": 1}))  # no pool start-up
    code, _, _ = run(capsys, "inspect", "tabletop", "--keyframe", "home", "--out", str(tmp_path / "k"), *SIZE)
    assert code == 0
    assert json.loads((tmp_path / "k" / "robot.json").read_text())["keyframe"] == "home"


def test_unknown_keyframe(capsys, stale_out):
    code, _, err = run(capsys, "inspect", "tabletop", "--keyframe", "wave", "--out", str(stale_out), *SIZE)
    assert code == 2
    line = error_line(err)
    assert "keyframe 'wave'" in line and "known: home" in line
    assert not (stale_out / "robot.json").exists()


def test_missing_file(capsys, tmp_path, stale_out):
    missing = tmp_path / "nowhere" / "robot.xml"
    code, _, err = run(capsys, "inspect", str(missing), "--out", str(stale_out), *SIZE)
    assert code == 2
    assert "does not exist" in error_line(err) and str(missing) in err
    assert not (stale_out / "robot.json").exists()


def test_xml_the_compiler_rejects(capsys, tmp_path, stale_out):
    xml = tmp_path / "bad.xml"
    xml.write_text(BAD_XML)
    code, _, err = run(capsys, "inspect", str(xml), "--out", str(stale_out), *SIZE)
    assert code == 2
    line = error_line(err)
    assert "could not compile" in line and "bogus" in line and "line 5" in line
    assert not (stale_out / "robot.json").exists()


def test_unknown_menagerie_name(capsys, stale_out):
    code, _, err = run(capsys, "inspect", "pal_tiag", "--out", str(stale_out), *SIZE)
    assert code == 2
    line = error_line(err)
    assert "'pal_tiag'" in line and "did you mean" in line and "pal_tiago" in line
    assert not (stale_out / "robot.json").exists()


def test_model_with_no_commandable_joint(capsys, tmp_path, stale_out):
    xml = tmp_path / "box.xml"
    xml.write_text(NO_JOINT_XML)
    code, _, err = run(capsys, "inspect", str(xml), "--out", str(stale_out), *SIZE)
    assert code == 2
    assert "no commandable joint" in error_line(err)
    assert not (stale_out / "robot.json").exists()


def test_urdf_with_missing_meshes(capsys, tmp_path, stale_out):
    urdf = tmp_path / "meshy.urdf"
    urdf.write_text(MESH_URDF)
    code, _, err = run(capsys, "inspect", str(urdf), "--out", str(stale_out), *SIZE)
    assert code == 2
    line = error_line(err)
    assert "missing_part.stl" in line and "meshdir" in line
    assert not (stale_out / "robot.json").exists()


def test_unwritable_out(capsys, tmp_path):
    afile = tmp_path / "a_file"
    afile.write_text("not a folder")
    code, _, err = run(capsys, "inspect", "tabletop", "--out", str(afile / "sub"), *SIZE)
    assert code == 2
    line = error_line(err)
    assert "not writable" in line and str(afile / "sub") in line
    assert afile.read_text() == "not a folder"


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into a read-only folder")
def test_read_only_out(capsys, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        code, _, err = run(capsys, "inspect", "tabletop", "--out", str(ro), *SIZE)
    finally:
        ro.chmod(0o700)
    assert code == 2 and "not writable" in error_line(err)


def test_a_failure_while_rendering_leaves_no_robot_json(capsys, monkeypatch, stale_out):
    def broken(*args, **kwargs):
        raise RenderError("offscreen rendering failed (test)")

    monkeypatch.setattr(crisp.inspect_cmd, "build_visual_dictionary", broken)
    code, _, err = run(capsys, "inspect", "tabletop", "--out", str(stale_out), *SIZE)
    assert code == 2 and "offscreen rendering failed (test)" in error_line(err)
    assert not (stale_out / "robot.json").exists()
    assert not (stale_out / "morphology.txt").exists()


@pytest.mark.parametrize("size", ["480", "8x8", "axb", "5000x10"])
def test_bad_size_is_a_usage_error(capsys, size, tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(["inspect", "tabletop", "--size", size, "--out", str(tmp_path)])
    assert exc.value.code == 2
    assert "size" in capsys.readouterr().err


def test_installed_command_in_a_subprocess(tmp_path):
    crisp = shutil.which("crisp", path=str(Path(sys.executable).parent)) or "crisp"
    missing = tmp_path / "missing.xml"
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    proc = subprocess.run([crisp, "inspect", str(missing), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"crisp: error: robot file {str(missing)!r} does not exist"]
    assert proc.stdout == ""
    assert not (tmp_path / "o" / "robot.json").exists()
