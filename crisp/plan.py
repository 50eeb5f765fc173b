"""Plan and Step: the Robot Behavior Generator's output (paper §III-B)."""

from __future__ import annotations

import json
from typing import Any

import attrs

from crisp.errors import ProgramError
from crisp.records import SECONDS, as_index, check_keys, check_span, check_timeline, loads


@attrs.frozen
class Step:
    """One timed step S_k of a behaviour plan.

    Attributes:
        index: 1-based position k in the plan.
        description: what the robot does, e.g. "Rotate the waist slightly to the left".
        start: start time in seconds from the beginning of the behaviour.
        end: end time in seconds (after ``start``).

    >>> Step(1, "Rotate the waist slightly to the left", 0.0, 1.0).duration
    1.0
    """

    index: int = attrs.field(converter=lambda v: as_index(v, "step number"),
                             metadata={"doc": "the step number k, 1 for the first", "json": "step"})
    description: str = attrs.field(metadata={"doc": "one clear movement of named body parts"})
    start: float = attrs.field(converter=SECONDS,
                               metadata={"doc": "start time in seconds from the beginning"})
    end: float = attrs.field(converter=SECONDS, metadata={"doc": "end time in seconds"})

    @description.validator
    def _check_description(self, attribute: attrs.Attribute, value: Any) -> None:
        if not isinstance(value, str) or not value.strip():
            raise ProgramError(f"step {self.index}: description must be non-empty text")

    def __attrs_post_init__(self) -> None:
        check_span(self.index, self.start, self.end)

    @property
    def duration(self) -> float:
        """``end - start`` in seconds."""
        return self.end - self.start

    def to_dict(self) -> dict[str, Any]:
        return {"step": self.index, "description": self.description,
                "start": self.start, "end": self.end}

    @classmethod
    def from_dict(cls, data: Any) -> Step:
        check_keys(data, "plan step", ("step", "description", "start", "end"), ())
        return cls(data["step"], data["description"], data["start"], data["end"])


@attrs.frozen
class Plan:
    """A behaviour plan: the robot-performable action and its ordered, timed steps.

    Steps are numbered 1..n, each ends after it starts, and none starts before the
    previous one ends. Gaps between steps are allowed (the robot holds its pose).

    Attributes:
        action: the action text the robot can perform, e.g. "Raise one arm and wave".
        steps: the steps in order.

    >>> p = Plan("Wave", (Step(1, "Raise the arm", 0, 1), Step(2, "Wave", 1, 3)))
    >>> p.duration
    3.0
    """

    action: str = attrs.field()
    steps: tuple[Step, ...] = attrs.field(converter=tuple)

    @action.validator
    def _check_action(self, attribute: attrs.Attribute, value: Any) -> None:
        if not isinstance(value, str) or not value.strip():
            raise ProgramError("plan action must be non-empty text describing what the robot does")

    def __attrs_post_init__(self) -> None:
        for s in self.steps:
            if not isinstance(s, Step):
                raise ProgramError(f"plan steps must be Step records, got {type(s).__name__}")
        check_timeline([(s.index, s.start, s.end) for s in self.steps], "plan")

    @property
    def duration(self) -> float:
        """End time of the last step, in seconds."""
        return self.steps[-1].end

    def to_dict(self) -> dict[str, Any]:
        return {"action": self.action, "steps": [s.to_dict() for s in self.steps]}

    @classmethod
    def from_dict(cls, data: Any) -> Plan:
        check_keys(data, "plan", ("action", "steps"), ())
        if not isinstance(data["steps"], list):
            raise ProgramError("plan 'steps' must be a list of steps")
        return cls(data["action"], [Step.from_dict(s) for s in data["steps"]])

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    @classmethod
    def from_json(cls, text: str) -> Plan:
        return cls.from_dict(loads(text, "plan"))
