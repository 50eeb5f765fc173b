"""The flow shared by the paper-robot examples, top to bottom: load a robot, show what the
analyzer found, then either run the whole pipeline with a real model or, offline, play a
hand-written motion program from ``examples/programs/``.

Each ``examples/<robot>.py`` calls :func:`run` with its robot, scenario and program.
"""

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from crisp import Budget, CrispError, MotionProgram, Pipeline, PipelineConfig, Robot  # noqa: E402
from crisp.render_cmd import render_program  # noqa: E402


def run(robot_name: str, scenario: str, programs: str, slug: str, description: str) -> None:
    """Load ``robot_name``, then run ``scenario`` with a real model, or offline play the
    hand-written program matching ``examples/programs/<programs>``."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--scripted", action="store_true",
                        help="no model: play the hand-written program from examples/programs/")
    parser.add_argument("--scenario", default=scenario)
    parser.add_argument("--out", type=Path, help="output folder (default runs/... or crisp-out/...)")
    args = parser.parse_args()

    # 1. Load the robot. The profile is read from the MJCF, no model involved: the joint set J
    #    with limits and default pose, body-part groups, and a morphology summary.
    robot = Robot.load(robot_name)
    profile = robot.profile
    print(profile.morphology)
    for group, joints in profile.groups.items():
        print(f"  {group:<10} {', '.join(joints)}")
    for follower in profile.followers:
        print(f"  {follower.name} follows {follower.leader} (x{follower.ratio:g})")
    for joint in profile.uncommandable:
        print(f"  {joint.name}: not commandable ({joint.reason})")
    for warning in profile.warnings:
        print(f"  note: {warning}")

    # 2. Pick the model. gpt-4o (the paper's) by default; any LiteLLM name via CRISP_MODEL.
    model = os.environ.get("CRISP_MODEL", "gpt-4o")
    api_base = os.environ.get("CRISP_API_BASE")
    key = {"anthropic": "ANTHROPIC_API_KEY", "gemini": "GEMINI_API_KEY"}.get(
        model.split("/")[0], "OPENAI_API_KEY")
    local = api_base is not None or model.startswith(("ollama/", "ollama_chat/"))
    offline = args.scripted or not (local or os.environ.get(key))

    if not offline:
        # 3a. The whole pipeline: analyzer -> planner -> codegen -> playback. The budget stops
        #     the run cleanly before call 60 or $1 (whichever comes first).
        config = PipelineConfig(budget=Budget(max_calls=60, max_cost=1.0))
        pipeline = Pipeline.from_model(model, api_base=api_base, config=config)
        out = args.out or Path("runs") / f"{time.strftime('%Y%m%d-%H%M%S')}-{robot_name}-{slug}"
        print(f"\n{model}: {args.scenario!r} -> {out}")
        try:
            behavior = pipeline.run(robot, args.scenario, out)
        except CrispError as err:
            again = f"crisp generate --resume {out} --model {model}"
            again += f" --api-base {api_base}" if api_base else ""
            raise SystemExit(f"stopped: {err}\n(continue with: {again})") from None
        print(behavior.summary())
        for step in behavior.plan.steps:
            print(f"  step {step.index} ({step.start:g}-{step.end:g} s): {step.description}")
        print(f"video:     {behavior.video}")
        print(f"keyframes: {behavior.visual_log.strip}")
        print(f"all artifacts in {behavior.run_dir}/")
        return

    # 3b. Offline: play a hand-written motion program (what the Joint Code Generator would write).
    if not args.scripted:
        print(f"\nno {key} set (and no CRISP_API_BASE): not calling {model}; use --scripted to"
              " skip this note. Playing the hand-written program instead.")
    found = sorted((Path(__file__).parent / "programs").glob(programs))
    if not found:
        raise SystemExit(f"no examples/programs/{programs} found; write one (see"
                         " examples/programs/README.md) or set a model key")
    program = MotionProgram.load(found[0])
    print(f"\nhand-written program {found[0].name} (written by hand, not by a model):"
          f" {program.action}")
    out = args.out or Path("crisp-out/examples") / robot_name
    result = render_program(robot, program, out)
    print(f"{len(program.steps)} steps, {result.trajectory.duration:.1f} s,"
          f" {len(result.visual_log.keyframes)} keyframes,"
          f" {len(result.safety.collisions)} self-collisions")
    for clip in result.program.clipped:
        print(f"  clipped: {clip.describe()}")
    print(f"video:     {result.video}")
    print(f"keyframes: {result.visual_log.strip}")
    print(f"joint trajectory for a real robot: {out}/trajectory.csv")
