"""Video: MP4 frame count and size, frames that move with the robot, optional GIF."""

from __future__ import annotations

import imageio.v2 as imageio
import numpy as np
import pytest

from crisp.backends.mujoco import MujocoSimulator
from crisp.motion import MotionProgram, StepMotion
from crisp.trajectory import program_to_trajectory
from crisp.video import frame_times, read_video, render_video_frames, write_gif, write_mp4

SIZE = (160, 120)
FPS = 10.0


@pytest.fixture(scope="module")
def filmed(robots, tmp_path_factory):
    """The tabletop raising its left arm over 1 s, then holding for the trajectory's 0.5 s."""
    robot = robots("tabletop")
    program = MotionProgram((StepMotion(
        1, 0.0, 1.0, {"left_shoulder_pitch": -2.2, "torso_yaw": 0.5}, description="raise"),))
    traj = program_to_trajectory(program, robot.profile)
    with MujocoSimulator(robot, size=SIZE, workers=1) as sim:
        pb = sim.play(traj)
        frames = render_video_frames(sim, pb, fps=FPS)
    out = tmp_path_factory.mktemp("video")
    return traj, frames, write_mp4(frames, out / "video.mp4", fps=FPS), out


def test_frame_times_cover_the_duration():
    np.testing.assert_allclose(frame_times(1.5, 10), np.arange(16) / 10)
    assert len(frame_times(5.0, 30)) == 151
    assert len(frame_times(0.99, 30)) == 30  # last frame at 29/30 s <= 0.99 s


def test_mp4_has_the_expected_frames_and_size(filmed):
    traj, frames, path, _ = filmed
    expected = len(frame_times(traj.duration, FPS))
    assert len(frames) == expected == 16
    decoded = read_video(path)
    assert len(decoded) == expected
    assert decoded[0].shape == (SIZE[1], SIZE[0], 3) and decoded[0].dtype == np.uint8
    # the decoded video is the rendered one, up to H.264 loss
    assert np.abs(decoded[5].astype(int) - frames[5].astype(int)).mean() < 6


def test_frames_change_while_moving_and_not_during_the_hold(filmed):
    _, frames, path, _ = filmed
    decoded = [f.astype(int) for f in read_video(path)]
    moving = [np.abs(decoded[i + 1] - decoded[i]).mean() for i in range(2, 8)]  # 0.2-0.8 s
    holding = [np.abs(decoded[i + 1] - decoded[i]).mean() for i in range(11, 15)]  # 1.1-1.5 s
    assert min(moving) > 0.5
    assert max(holding) < 0.2
    # rendered frames are exactly equal during the hold
    for i in range(10, 15):
        np.testing.assert_array_equal(frames[i], frames[i + 1])


def test_gif_written_when_asked(filmed):
    _, frames, _, out = filmed
    assert not (out / "video.gif").exists()
    path = write_gif(frames[::2], out / "video.gif", fps=FPS / 2, width=80)
    assert path.exists()
    gif = imageio.mimread(str(path))
    # identical frames of the hold may be merged into one longer GIF frame
    assert 2 <= len(gif) <= len(frames[::2])
    assert gif[0].shape[:2] == (60, 80)


def test_mp4_of_no_frames_is_an_error(tmp_path):
    from crisp.errors import ArtifactError

    with pytest.raises(ArtifactError, match="no frames"):
        write_mp4([], tmp_path / "empty.mp4")
    assert not list(tmp_path.iterdir())
