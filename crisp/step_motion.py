"""One step of a motion program: joint targets C_k, oscillations, and clip records."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import attrs

from crisp.errors import ProgramError
from crisp.records import (
    SECONDS,
    FrozenMap,
    _where,
    as_index,
    as_number,
    check_keys,
    check_span,
    fmt,
)


def _positive(value: Any, inst: Any, field: attrs.Attribute) -> float | None:
    if value is None and field.default is None:
        return None
    what = f"oscillation of {getattr(inst, 'joint', '?')!r}: {field.name}"
    out = as_number(value, what)
    if out <= 0:
        raise ProgramError(f"{what} must be > 0, got {fmt(out)}")
    return out


POSITIVE = attrs.Converter(_positive, takes_self=True, takes_field=True)


def _joint_name(inst: Any, attribute: attrs.Attribute, value: Any) -> None:
    if not isinstance(value, str) or not value:
        raise ProgramError(f"oscillation joint must be a joint name (text), got {value!r}")


@attrs.frozen
class Oscillation:
    """A back-and-forth motion of one joint about the step's target (a wave, a nod).

    The offset added to the joint is ``amplitude * sin(pi * h * s)`` for step phase
    s in [0, 1], where h is a whole number of half cycles (see :meth:`half_cycles`),
    so the offset is zero when the step starts and when it ends.

    Attributes:
        joint: the joint that oscillates.
        amplitude: peak offset from the target, > 0, in the joint's unit (rad or m).
        cycles: full back-and-forth cycles over the step (> 0); or
        frequency_hz: cycles per second (> 0). Give exactly one of the two.

    >>> Oscillation("left_wrist_yaw_joint", 0.4, cycles=3).half_cycles(2.0)
    6
    """

    joint: str = attrs.field(validator=_joint_name, metadata={"doc": "the joint that oscillates"})
    amplitude: float = attrs.field(
        converter=POSITIVE,
        metadata={"doc": "peak offset from the step's target, > 0, in the joint's unit"},
    )
    cycles: float | None = attrs.field(
        default=None, converter=POSITIVE,
        metadata={"doc": "full back-and-forth cycles over the step (give this or frequency_hz)"},
    )
    frequency_hz: float | None = attrs.field(
        default=None, converter=POSITIVE,
        metadata={"doc": "cycles per second (give this or cycles, not both)"},
    )

    def __attrs_post_init__(self) -> None:
        if (self.cycles is None) == (self.frequency_hz is None):
            got = "both" if self.cycles is not None else "neither"
            raise ProgramError(
                f"oscillation of {self.joint!r}: give exactly one of 'cycles' or "
                f"'frequency_hz' (got {got})"
            )

    def half_cycles(self, duration: float) -> int:
        """Whole half cycles h used over a step of ``duration`` s: 2*cycles (or
        2*frequency_hz*duration) rounded to the nearest integer, at least 1."""
        wanted = 2 * self.cycles if self.cycles is not None else 2 * self.frequency_hz * duration
        return max(1, round(wanted))

    def frequency(self, duration: float) -> float:
        """Effective frequency in Hz over a step of ``duration`` s."""
        return self.half_cycles(duration) / (2.0 * duration)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"joint": self.joint, "amplitude": self.amplitude}
        if self.cycles is not None:
            out["cycles"] = self.cycles
        else:
            out["frequency_hz"] = self.frequency_hz
        return out

    @classmethod
    def from_dict(cls, data: Any) -> Oscillation:
        check_keys(data, "oscillation", ("joint", "amplitude"), ("cycles", "frequency_hz"))
        return cls(data["joint"], data["amplitude"], data.get("cycles"), data.get("frequency_hz"))


def _targets(value: Any, inst: Any) -> FrozenMap:
    where = _where(inst)
    if not isinstance(value, Mapping):
        raise ProgramError(
            f"{where}: targets must be an object {{joint: value}}, got {type(value).__name__}"
        )
    out: dict[str, float] = {}
    for key, v in value.items():
        if not isinstance(key, str) or not key:
            raise ProgramError(f"{where}: target joint names must be text, got {key!r}")
        out[key] = as_number(v, f"{where}: target for {key!r}")
    return FrozenMap(out)


def _oscillations(value: Any, inst: Any) -> tuple[Oscillation, ...]:
    where = _where(inst)
    if isinstance(value, str | Mapping) or not isinstance(value, list | tuple):
        raise ProgramError(f"{where}: oscillations must be a list, got {type(value).__name__}")
    out = []
    for item in value:
        try:
            out.append(item if isinstance(item, Oscillation) else Oscillation.from_dict(item))
        except ProgramError as e:
            raise ProgramError(f"{where}: {e}") from None
    return tuple(out)


@attrs.frozen
class StepMotion:
    """The joint commands C_k of one step, self-contained (it carries its own timing).

    Attributes:
        step: the step number k (1-based).
        start: start time in seconds (copied from the plan step).
        end: end time in seconds (copied from the plan step).
        targets: {joint: value} each joint reaches at ``end`` (read-only mapping).
        oscillations: back-and-forth motions riding on the targets during the step.
        description: the plan step's text, for humans and critics.

    >>> m = StepMotion(1, 0.0, 1.0, {"left_elbow_joint": 1.2})
    >>> m.targets["left_elbow_joint"], m.joints
    (1.2, ('left_elbow_joint',))
    """

    step: int = attrs.field(
        converter=lambda v: as_index(v, "step number"), metadata={"doc": "the step number k"}
    )
    start: float = attrs.field(converter=SECONDS)
    end: float = attrs.field(converter=SECONDS)
    targets: FrozenMap = attrs.field(
        factory=FrozenMap, converter=attrs.Converter(_targets, takes_self=True),
        metadata={"doc": "{joint: value} the joint reaches at the step's end, in its unit"},
    )
    oscillations: tuple[Oscillation, ...] = attrs.field(
        default=(), converter=attrs.Converter(_oscillations, takes_self=True),
        metadata={"doc": "back-and-forth motions about the targets during the step"},
    )
    description: str = attrs.field(default="", metadata={"doc": "what the step does"})

    def __attrs_post_init__(self) -> None:
        if not isinstance(self.description, str):
            raise ProgramError(f"step {self.step}: description must be text")
        check_span(self.step, self.start, self.end)
        seen: set[str] = set()
        for o in self.oscillations:
            if o.joint in seen:
                raise ProgramError(
                    f"step {self.step}: joint {o.joint!r} has two oscillations; keep one"
                )
            seen.add(o.joint)

    @property
    def duration(self) -> float:
        """``end - start`` in seconds."""
        return self.end - self.start

    @property
    def joints(self) -> tuple[str, ...]:
        """Joints this step moves: targets first, then oscillating joints not targeted."""
        extra = [o.joint for o in self.oscillations if o.joint not in self.targets]
        return tuple(self.targets) + tuple(extra)

    @property
    def continuous(self) -> bool:
        """Whether the step has any oscillation (continuous motion, paper §III-D)."""
        return bool(self.oscillations)

    def to_dict(self) -> dict[str, Any]:
        return {
            "step": self.step, "description": self.description,
            "start": self.start, "end": self.end, "targets": dict(self.targets),
            "oscillations": [o.to_dict() for o in self.oscillations],
        }

    @classmethod
    def from_dict(cls, data: Any) -> StepMotion:
        where = f"step {data.get('step', '?')}" if isinstance(data, Mapping) else "step"
        check_keys(data, where, ("step", "start", "end"),
                   ("description", "targets", "oscillations"))
        return cls(data["step"], data["start"], data["end"], data.get("targets", {}),
                   data.get("oscillations", ()), data.get("description", ""))


@attrs.frozen
class Clip:
    """A value :meth:`MotionProgram.validate` changed to fit the joint's limits.

    Attributes:
        step: the step number.
        joint: the joint.
        requested: the value asked for.
        applied: the value used instead.
        what: ``"target"`` (a target value) or ``"amplitude"`` (an oscillation's
            amplitude, reduced so target ± amplitude stays inside the limits; 0.0
            means the oscillation was dropped because the target sits on a limit).

    >>> Clip(2, "left_elbow_joint", 3.0, 2.0944).describe()
    'step 2: left_elbow_joint target 3.0 clipped to 2.0944'
    """

    step: int = attrs.field(converter=lambda v: as_index(v, "clip step"))
    joint: str
    requested: float = attrs.field(converter=lambda v: as_number(v, "clip requested"))
    applied: float = attrs.field(converter=lambda v: as_number(v, "clip applied"))
    what: str = attrs.field(
        default="target", validator=attrs.validators.in_(("target", "amplitude"))
    )

    def describe(self) -> str:
        """One line for logs and for feeding back to a model."""
        return (f"step {self.step}: {self.joint} {self.what} {fmt(self.requested)} "
                f"clipped to {fmt(self.applied)}")

    def to_dict(self) -> dict[str, Any]:
        return attrs.asdict(self)

    @classmethod
    def from_dict(cls, data: Any) -> Clip:
        check_keys(data, "clip", ("step", "joint", "requested", "applied"), ("what",))
        return cls(**data)
