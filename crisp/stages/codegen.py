"""Joint Code Generator (paper §III-C): each plan step -> joint targets and oscillations.

Per step, two model calls with chain-of-thought then JSON: (1) candidate joints from J for
the step's description (text only); (2) the candidates' D_visual images — and only those —
to select the joint(s) and choose values by reference to the ±50 % panels. The reply is a
:class:`~crisp.motion.StepMotion`, validated against the robot (unknown joints re-asked with
the valid names, out-of-range values clipped and recorded).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import attrs

from crisp.backends.vlm import ImagePart, Message, Request, VLMClient
from crisp.errors import ProgramError, UnknownNameError, close_matches
from crisp.motion import MotionProgram, Plan, Step, StepMotion
from crisp.profile import RobotProfile
from crisp.schema import step_motion_schema
from crisp.stages.common import ask_record, prompt
from crisp.visual_dictionary import VisualDictionary

MAX_CANDIDATES = 8

CANDIDATES_SCHEMA = {
    "type": "object",
    "properties": {
        "reasoning": {"type": "string"},
        "candidates": {"type": "array", "items": {"type": "string"}, "minItems": 1},
    },
    "required": ["candidates"],
}


def joint_table(profile: RobotProfile) -> str:
    lines = []
    for j in profile.joints:
        lines.append(f"- {j.name}: {j.kind}, [{j.lower:.3g}, {j.upper:.3g}] {j.unit},"
                     f" default {j.default:.3g}, {j.group}")
    return "\n".join(lines)


def pose_text(pose: dict[str, float]) -> str:
    return ", ".join(f"{k}: {v:.3g}" for k, v in pose.items())


def motion_schema(candidates: list[str], profile: RobotProfile) -> dict[str, Any]:
    limits = {n: (profile.joint(n).lower, profile.joint(n).upper) for n in candidates}
    schema = step_motion_schema(candidates, limits)
    # out-of-range values are clipped and recorded, not rejected: the bounds are advice
    for prop in schema["properties"]["targets"]["properties"].values():
        prop.pop("minimum", None)
        prop.pop("maximum", None)
    schema["properties"]["reasoning"] = {"type": "string"}
    return schema


@attrs.frozen
class JointCodeGenerator:
    """Writes the MotionProgram of a Plan, one step at a time.

    Attributes:
        client: the VLM asked (it must accept images).
        max_reasks: re-asks per call after an invalid reply.
    """

    client: VLMClient
    max_reasks: int = 2

    def candidates(self, step: Step, plan: Plan, profile: RobotProfile) -> list[str]:
        text = prompt("codegen_candidates", robot=profile.robot, robot_action=plan.action,
                      step=step.index, start=f"{step.start:g}", end=f"{step.end:g}",
                      description=step.description, joint_table=joint_table(profile))
        request = Request("codegen.candidates", [Message.user(text)], schema=CANDIDATES_SCHEMA)

        def build(data: dict[str, Any]) -> list[str]:
            names = list(dict.fromkeys(str(n) for n in data["candidates"]))
            unknown = [n for n in names if n not in profile.joint_names]
            if unknown:
                hints = {n: close_matches(n, profile.joint_names, 2) for n in unknown}
                said = "; ".join(f"{n!r}" + (f" (did you mean {', '.join(h)}?)" if h else "")
                                 for n, h in hints.items())
                raise UnknownNameError(f"unknown joints {said}; valid joint names: "
                                       + ", ".join(profile.joint_names))
            return names[:MAX_CANDIDATES]

        names, _ = ask_record(self.client, request, build, max_reasks=self.max_reasks)
        return names

    def motion(self, step: Step, plan: Plan, profile: RobotProfile, dictionary: VisualDictionary,
               candidates: list[str], so_far: MotionProgram | None = None) -> MotionProgram:
        """The program ``so_far`` extended by this step, validated (clipping recorded)."""
        before = so_far.steps if so_far is not None else ()
        pose = dict(profile.defaults)
        for m in before:
            pose.update({k: float(v) for k, v in m.targets.items()})
        rows, images = [], []
        for name in candidates:
            entry, joint = dictionary.entry(name), profile.joint(name)
            minus, default, plus = entry.values
            rows.append(f"- image {len(images) + 1}: {name} ({joint.group}), range"
                        f" [{joint.lower:.3g}, {joint.upper:.3g}] {joint.unit}; panels:"
                        f" -50% = {minus:.3g}, default = {default:.3g}, +50% = {plus:.3g}")
            images.append(ImagePart(Path(entry.image).read_bytes()))
        text = prompt("codegen_motion", robot=profile.robot, robot_action=plan.action,
                      step=step.index, start=f"{step.start:g}", end=f"{step.end:g}",
                      description=step.description, current_pose=pose_text(pose),
                      candidate_table="\n".join(rows))
        request = Request("codegen.motion", [Message.user(text, *images)],
                          schema=motion_schema(candidates, profile))

        def build(data: dict[str, Any]) -> MotionProgram:
            if int(data.get("step", step.index)) != step.index:
                raise ProgramError(f"this reply is for step {step.index}, not step {data['step']}")
            motion = StepMotion(step.index, step.start, step.end, data.get("targets", {}),
                                data.get("oscillations", ()), step.description)
            if not motion.joints:
                raise ProgramError(f"step {step.index} commands no joint; command at least one"
                                   f" of: {', '.join(candidates)}")
            return MotionProgram(before + (motion,), robot=profile.robot,
                                 action=plan.action).validate(profile)

        program, _ = ask_record(self.client, request, build, max_reasks=self.max_reasks)
        return program

    def generate(
        self,
        plan: Plan,
        profile: RobotProfile,
        dictionary: VisualDictionary,
        *,
        done: MotionProgram | None = None,
        on_step: Callable[[int, MotionProgram], None] | None = None,
    ) -> MotionProgram:
        """The whole program. ``done`` holds the first steps of a resumed run; after each
        new step the program so far is passed to ``on_step``."""
        program = done
        for step in plan.steps[len(done.steps) if done is not None else 0:]:
            names = self.candidates(step, plan, profile)
            program = self.motion(step, plan, profile, dictionary, names, program)
            if on_step:
                on_step(step.index, program)
        if program is None:
            raise ProgramError("the plan has no steps")
        return program

    def __call__(self, plan: Plan, profile: RobotProfile, dictionary: VisualDictionary,
                 **kwargs: Any) -> MotionProgram:
        return self.generate(plan, profile, dictionary, **kwargs)
