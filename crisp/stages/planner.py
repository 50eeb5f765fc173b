"""Robot Behavior Generator (paper §III-B): situation -> robot-performable action -> timed Plan."""

from __future__ import annotations

from typing import Any

import attrs

from crisp.backends.vlm import Message, Request, VLMClient
from crisp.errors import ProgramError
from crisp.motion import Plan, Step
from crisp.profile import RobotProfile
from crisp.schema import plan_steps_schema
from crisp.stages.common import ask_record, prompt

TRANSLATE_SCHEMA = {
    "type": "object",
    "properties": {
        "human_response": {"type": "string", "minLength": 1},
        "robot_action": {"type": "string", "minLength": 1},
    },
    "required": ["human_response", "robot_action"],
}

STEPS_SCHEMA = plan_steps_schema()


def groups_text(profile: RobotProfile) -> str:
    return "\n".join(f"- {group}: {', '.join(names)}" for group, names in profile.groups.items())


@attrs.frozen
class Translation:
    """What a person would do, and what this robot can do instead."""

    human_response: str
    robot_action: str


@attrs.frozen
class Planner:
    """Two model calls: translate the social response for this robot, then time its steps.

    >>> from crisp.backends.scripted import ScriptedVLM
    >>> planner = Planner(ScriptedVLM({
    ...     "plan.translate": {"human_response": "wave", "robot_action": "raise the arm"},
    ...     "plan.steps": {"steps": [{"step": 1, "description": "raise", "start": 0, "end": 1}]}}))
    """

    client: VLMClient
    max_duration_s: float = 20.0
    min_step_s: float = 0.3
    max_reasks: int = 2

    def translate(self, scenario: str, profile: RobotProfile) -> Translation:
        text = prompt("plan_translate", scenario=scenario, robot=profile.robot,
                      morphology=profile.summary, groups=groups_text(profile))
        request = Request("plan.translate", [Message.user(text)], schema=TRANSLATE_SCHEMA)
        record, _ = ask_record(self.client, request, lambda d: Translation(
            d["human_response"].strip(), d["robot_action"].strip()), max_reasks=self.max_reasks)
        return record

    def _build_plan(self, action: str, data: dict[str, Any]) -> Plan:
        steps = [Step(s["step"], s["description"], s["start"], s["end"]) for s in data["steps"]]
        plan = Plan(action, tuple(steps))
        for s in plan.steps:
            if s.end - s.start < self.min_step_s - 1e-9:
                raise ProgramError(
                    f"step {s.index} lasts {s.end - s.start:.2f} s; each step needs at least"
                    f" {self.min_step_s} s")
        if plan.duration > self.max_duration_s + 1e-9:
            raise ProgramError(
                f"the plan lasts {plan.duration:.1f} s; keep it within {self.max_duration_s} s")
        return plan

    def plan(self, scenario: str, profile: RobotProfile,
             translation: Translation | None = None) -> tuple[Translation, Plan]:
        """The robot action for ``scenario`` and its timed steps."""
        translation = translation or self.translate(scenario, profile)
        text = prompt("plan_steps", scenario=scenario, robot=profile.robot,
                      morphology=profile.summary, robot_action=translation.robot_action,
                      max_duration=f"{self.max_duration_s:g}")
        request = Request("plan.steps", [Message.user(text)], schema=STEPS_SCHEMA)
        plan, _ = ask_record(self.client, request,
                             lambda d: self._build_plan(translation.robot_action, d),
                             max_reasks=self.max_reasks)
        return translation, plan

    def __call__(self, scenario: str, profile: RobotProfile) -> tuple[Translation, Plan]:
        return self.plan(scenario, profile)
