"""Videos of a playback: MP4 (H.264 through imageio-ffmpeg) and optional GIF."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from crisp.errors import ArtifactError


def frame_times(duration: float, fps: float) -> np.ndarray:
    """Video frame times 0, 1/fps, ... covering ``duration`` (the last frame at <= duration)."""
    count = int(np.floor(duration * fps + 1e-9)) + 1
    return np.arange(count) / fps


def render_video_frames(simulator, playback, fps: float = 30.0,
                        progress: Callable[[int, int], None] | None = None) -> list[np.ndarray]:
    """Frames of ``playback`` at ``fps`` from the simulator's observer camera (video quality)."""
    times = frame_times(float(playback.times[-1]), fps)
    states = [playback.qpos_at(t) for t in times]
    return simulator.render(states, simulator.observer, quality="video", progress=progress)


def write_mp4(frames: Sequence[np.ndarray], path: str | Path, fps: float = 30.0) -> Path:
    """Encode ``frames`` as H.264 MP4 (yuv420p, playable everywhere), atomically."""
    import imageio.v2 as imageio

    if not frames:
        raise ArtifactError("no frames to write")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    h, w = frames[0].shape[:2]
    try:
        writer = imageio.get_writer(
            str(tmp), format="FFMPEG", mode="I", fps=fps, codec="libx264", quality=7,
            pixelformat="yuv420p", macro_block_size=2,
            ffmpeg_log_level="error",
        )
        with writer:
            for frame in frames:
                writer.append_data(_even(frame))
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise ArtifactError(f"cannot write video {str(path)!r}: {err}") from None
    return path


def _even(frame: np.ndarray) -> np.ndarray:
    h, w = frame.shape[:2]
    return frame[: h - h % 2, : w - w % 2]


def write_gif(frames: Sequence[np.ndarray], path: str | Path, fps: float = 15.0,
              width: int = 320) -> Path:
    """A small looping GIF (every other frame at 30 fps, resized to ``width``)."""
    import cv2
    import imageio.v2 as imageio

    path = Path(path)
    small = []
    for frame in frames:
        h, w = frame.shape[:2]
        small.append(cv2.resize(frame, (width, round(h * width / w)), interpolation=cv2.INTER_AREA))
    tmp = path.with_name(f".{path.stem}.tmp.gif")
    imageio.mimsave(str(tmp), small, duration=1.0 / fps, loop=0)
    os.replace(tmp, path)
    return path


def read_video(path: str | Path) -> list[np.ndarray]:
    """Decoded frames of a video (for checks and replays)."""
    import imageio.v2 as imageio

    reader = imageio.get_reader(str(path), format="FFMPEG")
    try:
        return [np.asarray(f) for f in reader]
    finally:
        reader.close()
