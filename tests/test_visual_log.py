"""The visual log V (paper §III-D): keyframes per step, full + zoom, ablations M3 and M4."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from crisp.backends.mujoco import MujocoSimulator
from crisp.backends.render import Renderer
from crisp.fileio import read_png
from crisp.motion import MotionProgram
from crisp.trajectory import program_to_trajectory
from crisp.visual_log import VisualLog, capture_visual_log

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "programs"
SIZE = (160, 120)
WAVE_STEP = 3  # tabletop_wave.json: steps 1, 2, 4 single targets; step 3 waves the left wrist


@pytest.fixture(scope="module")
def played(robots):
    robot = robots("tabletop")
    program = MotionProgram.load(EXAMPLES / "tabletop_wave.json").validate(robot.profile)
    traj = program_to_trajectory(program, robot.profile)
    with MujocoSimulator(robot, size=SIZE, workers=1) as sim:
        yield sim, sim.play(traj), traj, program


@pytest.fixture(scope="module")
def log(played, tmp_path_factory):
    sim, pb, traj, program = played
    return capture_visual_log(sim, pb, traj, program, tmp_path_factory.mktemp("vlog"))


def test_keyframe_images_show_the_pose_of_their_time(played, log):
    sim, pb, traj, _ = played
    with Renderer(sim.robot, sim.presets["critic"]) as renderer:
        for k in log.keyframes:
            expected = renderer.render(pb.qpos_at(k.time), sim.observer)
            image = read_png(k.full)
            assert image.shape == (SIZE[1], SIZE[0], 3)
            assert np.abs(image.astype(int) - expected).max() <= 2, k.full
            # the recorded values are the trajectory's at that time
            i = traj.index_at(k.time)
            assert k.values == pytest.approx(dict(zip(traj.joint_names, traj.values[i], strict=True)))
    # and opposite turning points of the wave really are different images
    waves = log.for_step(WAVE_STEP)
    up = next(k for k in waves if k.values["left_wrist"] > 0.5)
    down = next(k for k in waves if k.values["left_wrist"] < -0.5)
    assert np.abs(read_png(up.full).astype(int) - read_png(down.full)).max() > 30


def test_one_keyframe_per_target_step_turning_points_for_the_wave(played, log):
    _, _, _, program = played
    assert log.mode == "keyframes" and log.zoom
    for step in program.steps:
        frames = log.for_step(step.step)
        if step.oscillations:
            assert 1 < len(frames) <= 4
            assert {k.reason for k in frames} == {"turning-point"}
            assert all(step.start < k.time < step.end for k in frames)
        else:
            assert len(frames) == 1
            assert frames[0].reason == "step-complete"
            assert frames[0].time == pytest.approx(step.end)
            assert set(frames[0].joints) == set(step.targets)
    # 3 cycles = 6 turning points, capped at max_per_step=4
    assert log.per_step() == {1: 1, 2: 1, 3: 4, 4: 1}
    times = [k.time for k in log.keyframes]
    assert times == sorted(times)


def test_max_per_step_caps_the_turning_points(played, tmp_path):
    sim, pb, traj, program = played
    small = capture_visual_log(sim, pb, traj, program, tmp_path, max_per_step=2, zoom=False)
    assert small.per_step()[WAVE_STEP] == 2


def test_zoom_images_exist_and_m4_drops_them(played, log, tmp_path):
    for k in log.keyframes:
        assert Path(k.full).is_file() and Path(k.zoom).is_file()
        assert k.images == (k.full, k.zoom)
        assert read_png(k.zoom).shape == (SIZE[1], SIZE[0], 3)
    sim, pb, traj, program = played
    m4 = capture_visual_log(sim, pb, traj, program, tmp_path, zoom=False)
    assert m4.zoom is False
    assert not list((tmp_path / "keyframes").glob("*zoom*"))
    assert all(k.zoom == "" for k in m4.keyframes)
    assert len(m4.image_paths) * 2 == len(log.image_paths)
    assert [k.time for k in m4.keyframes] == [k.time for k in log.keyframes]


def test_temporal_mode_m3(played, tmp_path):
    sim, pb, traj, program = played
    m3 = capture_visual_log(sim, pb, traj, program, tmp_path, mode="temporal",
                            temporal_per_step=3, zoom=False)
    assert m3.mode == "temporal"
    assert {k.reason for k in m3.keyframes} == {"temporal-sample"}
    assert m3.per_step() == {s.step: 3 for s in program.steps}
    for step in program.steps:
        assert m3.for_step(step.step)[-1].time == pytest.approx(step.end)


def test_unknown_mode_is_a_clear_error(played, tmp_path):
    from crisp.errors import CrispError

    sim, pb, traj, program = played
    with pytest.raises(CrispError, match="temporal"):
        capture_visual_log(sim, pb, traj, program, tmp_path, mode="multiview")


def test_keyframe_strip(log):
    strip = read_png(log.strip)
    assert Path(log.strip).name == "keyframes.png"
    h, w, _ = strip.shape
    thumb_h = 240 * SIZE[1] // SIZE[0]  # 240 px wide thumbnails, full above zoom
    assert 4 * 240 <= w <= 4 * 240 + 200  # the widest row: the wave's four keyframes
    assert 4 * 2 * thumb_h <= h <= 4 * (2 * thumb_h + 120)  # four steps, labelled


def test_visual_log_json_round_trip(log):
    path = Path(log.strip).parent / "visual_log.json"
    assert path.is_file()
    again = VisualLog.load(path)
    assert again == log
    assert again.image_paths == log.image_paths


def test_zoom_view_contains_the_moved_body(played, log):
    sim, pb, _, _ = played
    model = sim.robot.model
    data = mujoco.MjData(model)
    fovy = float(model.vis.global_.fovy)
    hand = model.body("left_hand").id
    step = log.for_step(WAVE_STEP)
    zoom = sim.zoom_view(["left_wrist"], [k.values for k in step])
    assert zoom.distance < 0.7 * sim.observer.distance
    for k in step:
        data.qpos[:] = pb.qpos_at(k.time)
        mujoco.mj_kinematics(model, data)
        col, row = zoom.project(data.xpos[hand], fovy, *SIZE)
        assert 0 <= col < SIZE[0] and 0 <= row < SIZE[1], (k.time, col, row)


def test_render_pool_gives_the_same_images(played, log):
    """The default process-pool path (workers=2) renders what one process renders."""
    sim, pb, _, _ = played
    jobs = [(pb.qpos_at(k.time), sim.observer) for k in log.keyframes]
    with MujocoSimulator(sim.robot, size=SIZE, workers=2) as pooled:
        images = pooled.render_jobs(jobs, quality="critic")
        assert pooled._pool._pool is not None  # really went through the worker processes
    assert len(images) == len(jobs)
    for k, image in zip(log.keyframes, images, strict=True):
        assert np.abs(image.astype(int) - read_png(k.full)).max() <= 2
