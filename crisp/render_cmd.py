"""`crisp render ROBOT PROGRAM.json`: a program played, filmed, keyframed and checked."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

import attrs

from crisp.backends.mujoco import MujocoSimulator
from crisp.backends.simulator import Playback
from crisp.fileio import ensure_writable_dir, write_json_atomic
from crisp.motion import MotionProgram
from crisp.robot import Robot
from crisp.safety import SafetyReport, safety_report
from crisp.trajectory import Trajectory, program_to_trajectory
from crisp.video import render_video_frames, write_gif, write_mp4
from crisp.visual_log import VisualLog, capture_visual_log


@attrs.frozen(eq=False)
class RenderResult:
    program: MotionProgram
    trajectory: Trajectory
    playback: Playback
    visual_log: VisualLog
    safety: SafetyReport
    video: Path
    out_dir: Path


def render_program(
    robot,
    program: MotionProgram,
    out_dir: str | Path,
    *,
    physics: bool = False,
    fps: float = 30.0,
    size: tuple[int, int] = (480, 360),
    gif: bool = False,
    rate_hz: float = 60.0,
    max_per_step: int = 4,
    simulator: MujocoSimulator | None = None,
    progress: Callable[[str], Callable[[int, int], None] | None] = lambda label: None,
) -> RenderResult:
    """Play ``program`` and write video.mp4, keyframes/, keyframes.png, trajectory.csv/json,
    safety.json (and playback.json in physics mode) into ``out_dir``."""
    out = ensure_writable_dir(out_dir)
    robot = Robot.load(robot)
    program = program.validate(robot.profile)
    trajectory = program_to_trajectory(program, robot.profile, rate_hz=rate_hz)
    trajectory.to_csv(out / "trajectory.csv")
    trajectory.to_json(out / "trajectory.json")
    own = simulator is None
    sim = simulator or MujocoSimulator(robot, size=size)
    try:
        playback = sim.play(trajectory, physics=physics)
        write_json_atomic(out / "playback.json", playback.report())
        frames = render_video_frames(sim, playback, fps=fps, progress=progress("video"))
        video = write_mp4(frames, out / "video.mp4", fps=fps)
        if gif:
            write_gif(frames[::2], out / "video.gif", fps=fps / 2)
        log = capture_visual_log(sim, playback, trajectory, program, out,
                                 max_per_step=max_per_step, progress=progress("keyframes"))
    finally:
        if own:
            sim.close()
    report = safety_report(robot, trajectory, playback)
    report.save(out / "safety.json")
    return RenderResult(program, trajectory, playback, log, report, video, out)


def run(args: argparse.Namespace) -> int:
    from crisp.cli import Progress

    robot = Robot.load(args.robot)
    program = MotionProgram.load(args.program)
    out = Path(args.out or f"crisp-out/render-{Path(args.program).stem}")
    result = render_program(robot, program, out, physics=args.physics, fps=args.fps,
                            size=args.size, gif=args.gif,
                            progress=lambda label: Progress(f"rendering {label}"))
    log, safety = result.visual_log, result.safety
    print(f"{robot.name}: {len(program.steps)} steps, {program.duration:.2f} s"
          f" (+{result.trajectory.duration - program.duration:.1f} s hold),"
          f" {len(log.keyframes)} keyframes " + str(dict(sorted(log.per_step().items()))))
    for c in program.clipped:
        print(f"clipped: {c.describe()}")
    if result.playback.mode == "physics":
        rep = result.playback.report()
        print(f"physics tracking: worst {rep['worst_joint']} lagged {rep['worst_error']:.3f}")
    if safety.collisions:
        print(f"self-collisions: {len(safety.collisions)}")
        for c in safety.collisions[:5]:
            print(f"  {c.body1} x {c.body2} at {c.start:.2f}-{c.end:.2f} s, depth {c.max_depth*1000:.0f} mm")
    else:
        print("self-collisions: none")
    print(f"wrote {out}/video.mp4, keyframes.png, keyframes/, trajectory.csv, trajectory.json,"
          " safety.json")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    from crisp.cli import parse_size

    p = sub.add_parser("render", help="play a motion program: video, keyframes, safety report")
    p.add_argument("robot", help="menagerie name, built-in name, MJCF/URDF file or robot folder")
    p.add_argument("program", help="motion program JSON file")
    p.add_argument("--out", help="output folder (default crisp-out/render-PROGRAM)")
    p.add_argument("--physics", action="store_true",
                   help="track the trajectory with the robot's position actuators (fixed base)")
    p.add_argument("--fps", type=float, default=30.0, help="video frame rate (default 30)")
    p.add_argument("--size", type=parse_size, default=(480, 360), help="image size WxH")
    p.add_argument("--gif", action="store_true", help="also write video.gif")
    p.set_defaults(run=run)
