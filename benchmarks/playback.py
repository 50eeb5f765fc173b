"""Benchmark of playback rendering: the G1 wave filmed and keyframed.

The G1 wave (``examples/programs/g1_wave.json``, 5 s sampled at 60 Hz, no final hold) is
played kinematically, rendered to a 30 fps video at 480x360 with the ``video`` preset and
keyframed (full + zoom) with the ``critic`` preset, through ``MujocoSimulator`` with its
default render pool. Times are split into: simulator set-up (observer framing), pool start
(first batch, which spawns the workers), video frames, keyframes, MP4 encode.

Side by side, the same video frames are rendered in one process with MuJoCo's default
offscreen settings (``RenderSettings.preset("mujoco-default")``: 4x MSAA, 4096 shadow map,
reflections) by a plain ``Renderer``.

Goals: the whole behaviour (set-up + pool start + video + keyframes + encode) <= 8 s, and
the video frames >= 4x faster than the default-settings render.

Run: ``MENAGERIE_ROOT=... /work/venv/bin/python benchmarks/playback.py``; writes
``benchmarks/results/playback.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import attrs

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MUJOCO_GL", "egl")
_SHARED = ROOT.parent / "shared" / "menagerie"
if "MENAGERIE_ROOT" not in os.environ and _SHARED.is_dir():
    os.environ["MENAGERIE_ROOT"] = str(_SHARED)

from crisp.backends.mujoco import MujocoSimulator  # noqa: E402
from crisp.backends.parallel import default_workers  # noqa: E402
from crisp.backends.render import Renderer, RenderSettings, observer_view  # noqa: E402
from crisp.motion import MotionProgram  # noqa: E402
from crisp.robot import Robot  # noqa: E402
from crisp.trajectory import program_to_trajectory  # noqa: E402
from crisp.video import frame_times, write_mp4  # noqa: E402
from crisp.visual_log import capture_visual_log  # noqa: E402

PROGRAM = ROOT / "examples" / "programs" / "g1_wave.json"
OUT = ROOT / "benchmarks" / "results" / "playback.json"
SIZE = (480, 360)
FPS = 30.0
RATE_HZ = 60.0
GOAL_TOTAL_S = 8.0
GOAL_SPEEDUP = 4.0


def _clock():
    start = time.perf_counter()
    return lambda: time.perf_counter() - start


def run(default_frames: int | None) -> dict:
    t = _clock()
    robot = Robot.load("unitree_g1")
    load_s = t()
    program = MotionProgram.load(PROGRAM).validate(robot.profile)
    traj = program_to_trajectory(program, robot.profile, rate_hz=RATE_HZ, hold_s=0.0)
    times = frame_times(traj.duration, FPS)

    with tempfile.TemporaryDirectory() as tmp:
        t = _clock()
        sim = MujocoSimulator(robot, size=SIZE)  # default workers: the render pool
        setup_s = t()
        try:
            t = _clock()
            playback = sim.play(traj)
            states = [playback.qpos_at(x) for x in times]
            play_s = t()

            # The pool starts on the first batch larger than one chunk; a first batch of
            # chunk + 1 frames (the video's first frames) pays the worker start-up.
            first = sim._pool.chunk + 1
            t = _clock()
            frames = sim.render(states[:first], sim.observer, quality="video")
            pool_start_s = t()
            t = _clock()
            frames += sim.render(states[first:], sim.observer, quality="video")
            video_s = t()

            t = _clock()
            log = capture_visual_log(sim, playback, traj, program, Path(tmp) / "log")
            keyframes_s = t()

            t = _clock()
            write_mp4(frames, Path(tmp) / "video.mp4", fps=FPS)
            encode_s = t()
            workers = sim._pool.workers
        finally:
            sim.close()

    # MuJoCo's default offscreen settings, one process, the same frames.
    n_default = len(states) if default_frames is None else min(default_frames, len(states))
    default_settings = RenderSettings.preset("mujoco-default", *SIZE)
    t = _clock()
    renderer = Renderer(robot, default_settings)
    default_setup_s = t()
    try:
        t = _clock()
        for q in states[:n_default]:
            renderer.render(q, sim.observer)
        default_render_s = t()
    finally:
        renderer.close()
    default_per_frame = default_render_s / n_default
    # where set-up goes: one fit of the observer camera (the simulator does one, and every
    # Renderer -- each pool worker, once per preset -- does its own)
    t = _clock()
    observer_view(robot, SIZE[0] / SIZE[1])
    observer_fit_s = t()
    default_video_s = default_per_frame * len(states)

    ours_video_s = pool_start_s + video_s  # every video frame, including the first batch
    total_s = setup_s + play_s + pool_start_s + video_s + keyframes_s + encode_s
    return {
        "benchmark": "playback",
        "program": str(PROGRAM.relative_to(ROOT)),
        "robot": robot.name,
        "behaviour_s": traj.duration,
        "trajectory_rate_hz": RATE_HZ,
        "trajectory_samples": len(traj),
        "video": {"fps": FPS, "frames": len(states), "size": list(SIZE),
                  "preset": "video", "settings": attrs.asdict(sim.presets["video"])},
        "keyframes": {"count": len(log.keyframes), "images": len(log.image_paths),
                      "preset": "critic", "settings": attrs.asdict(sim.presets["critic"])},
        "workers": workers,
        "seconds": {
            "robot_load": round(load_s, 3),
            "simulator_setup": round(setup_s, 3),
            "playback": round(play_s, 3),
            "pool_start": round(pool_start_s, 3),
            "video_frames": round(video_s, 3),
            "keyframes": round(keyframes_s, 3),
            "encode": round(encode_s, 3),
            "total": round(total_s, 3),
        },
        "observer_view_fit_s": round(observer_fit_s, 3),
        "pool_start_note": f"first batch of {first} video frames, spawning {workers} workers",
        "video_frames_per_second": round(len(states) / ours_video_s, 2),
        "video_frames_per_second_after_start": round((len(states) - first) / video_s, 2),
        "mujoco_default": {
            "preset": "mujoco-default", "settings": attrs.asdict(default_settings),
            "processes": 1, "frames_rendered": n_default,
            "renderer_setup_s": round(default_setup_s, 3),
            "seconds_per_frame": round(default_per_frame, 4),
            "video_s": round(default_video_s, 3),
            "frames_per_second": round(1.0 / default_per_frame, 2),
        },
        "speedup_vs_mujoco_default": round(default_video_s / ours_video_s, 2),
        "speedup_vs_mujoco_default_after_start": round(
            default_per_frame * (len(states) - first) / video_s, 2),
        "goals": {
            "total_s_max": GOAL_TOTAL_S, "total_met": total_s <= GOAL_TOTAL_S,
            "speedup_min": GOAL_SPEEDUP,
            "speedup_met": default_video_s / ours_video_s >= GOAL_SPEEDUP,
        },
        "machine": {
            "python": platform.python_version(), "platform": platform.platform(),
            "usable_cores": len(os.sched_getaffinity(0)), "default_workers": default_workers(),
            "load_average_at_end": [round(x, 2) for x in os.getloadavg()],
            "MUJOCO_GL": os.environ.get("MUJOCO_GL"),
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--default-frames", type=int, default=None,
                        help="render only this many frames with the default settings and"
                             " extrapolate (default: all of them)")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    result = run(args.default_frames)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: result[k] for k in ("seconds", "video_frames_per_second",
                                             "speedup_vs_mujoco_default", "goals")}, indent=2))


if __name__ == "__main__":
    main()
