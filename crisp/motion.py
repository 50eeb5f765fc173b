"""Plans and motion programs: what the robot does, step by step, in joint values.

A :class:`Plan` is the Robot Behavior Generator's output (paper §III-B): an action
text and timed step descriptions. A :class:`MotionProgram` is the Joint Code
Generator's output (§III-C): for every step k the joint commands
C_k = {(j*, v*), ...} plus optional oscillations (waves, nods) about those targets.
Checking a program against a robot (unknown joints, limits) is
:meth:`MotionProgram.validate`; :func:`step_motion_schema` gives the JSON Schema of
one step's reply, generated from the same records.
"""

from __future__ import annotations

import json
import operator
import os
from collections.abc import Mapping
from typing import Any

import attrs

from crisp.errors import ProgramError, close_matches
from crisp.fileio import write_text_atomic
from crisp.plan import Plan, Step
from crisp.records import (
    MAX_OSCILLATION_HZ,
    SECONDS,
    FrozenMap,
    _where,
    as_index,
    as_number,
    check_keys,
    check_span,
    check_timeline,
    fmt,
    loads,
)

__all__ = ["Clip", "FrozenMap", "MotionProgram", "Oscillation", "Plan", "Step", "StepMotion"]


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


def _unknown_joint(step: int, name: str, profile: Any) -> str:
    for f in profile.followers:
        if f.name == name:
            return (f"step {step}: {name!r} is not commandable, it follows {f.leader!r} "
                    f"({name} = {fmt(f.offset)} + {fmt(f.ratio)} * {f.leader}); "
                    f"command {f.leader!r} instead")
    for u in getattr(profile, "uncommandable", ()):
        if u.name == name:
            return f"step {step}: {name!r} cannot be commanded ({u.reason})"
    hint = close_matches(name, profile.joint_names)
    maybe = f" (did you mean {', '.join(repr(h) for h in hint)}?)" if hint else ""
    return f"step {step}: unknown joint {name!r}{maybe}"


@attrs.frozen
class MotionProgram:
    """The complete control sequence C = {C_1, ..., C_m}: one StepMotion per step.

    Construction checks the timeline (steps 1..m in order, no overlaps);
    :meth:`validate` checks the program against a robot.

    Attributes:
        steps: the step motions in order.
        clipped: values :meth:`validate` changed to fit the limits.
        robot: the robot the program is for (e.g. ``"unitree_g1"``), or ``""``.
        action: the plan's action text, or ``""``.

    >>> p = MotionProgram((StepMotion(1, 0.0, 1.0, {"waist_yaw_joint": 0.3}),))
    >>> p.duration, p.joints_used
    (1.0, ('waist_yaw_joint',))
    """

    steps: tuple[StepMotion, ...] = attrs.field(converter=tuple)
    clipped: tuple[Clip, ...] = attrs.field(default=(), converter=tuple)
    robot: str = attrs.field(default="", validator=attrs.validators.instance_of(str))
    action: str = attrs.field(default="", validator=attrs.validators.instance_of(str))

    def __attrs_post_init__(self) -> None:
        for s in self.steps:
            if not isinstance(s, StepMotion):
                raise ProgramError(f"program steps must be StepMotion records, got {s!r}")
        check_timeline([(s.step, s.start, s.end) for s in self.steps], "program")

    @property
    def duration(self) -> float:
        """End time of the last step, in seconds."""
        return self.steps[-1].end

    @property
    def joints_used(self) -> tuple[str, ...]:
        """Every joint any step moves, in first-use order."""
        return tuple(dict.fromkeys(j for s in self.steps for j in s.joints))

    def step(self, index: int) -> StepMotion:
        """The step numbered ``index``."""
        try:
            k = operator.index(index)
        except TypeError:
            k = 0
        if 1 <= k <= len(self.steps) and not isinstance(index, bool):
            return self.steps[k - 1]
        raise ProgramError(f"no step {index!r}; the program has steps 1..{len(self.steps)}")

    def with_step(self, index: int, motion: StepMotion) -> MotionProgram:
        """A copy with step ``index`` replaced by ``motion`` (its clip records dropped)."""
        self.step(index)
        if not isinstance(motion, StepMotion):
            raise ProgramError(f"replacement for step {index} must be a StepMotion")
        if motion.step != index:
            raise ProgramError(
                f"replacement is numbered step {motion.step} but replaces step {index}"
            )
        steps = self.steps[: index - 1] + (motion,) + self.steps[index:]
        return attrs.evolve(self, steps=steps,
                            clipped=tuple(c for c in self.clipped if c.step != index))

    @classmethod
    def from_plan(cls, plan: Any, per_step_motions: Any, robot: str = "") -> MotionProgram:
        """Join a :class:`Plan` with per-step motions (timing, text from the plan).

        ``per_step_motions`` is a list aligned with ``plan.steps`` or a mapping
        {step number: motion}; each motion is a :class:`StepMotion` or a reply dict
        with ``targets``/``oscillations`` (and optionally ``step``, ``description``).
        """
        n = len(plan.steps)
        if isinstance(per_step_motions, Mapping):
            given = {as_index(k, "step number"): v for k, v in per_step_motions.items()}
        else:
            items = list(per_step_motions)
            if len(items) != n:
                raise ProgramError(f"plan has {n} steps but {len(items)} step motions were given")
            given = {s.index: m for s, m in zip(plan.steps, items, strict=True)}
        extra = sorted(set(given) - {s.index for s in plan.steps})
        if extra:
            raise ProgramError(f"motions given for steps {extra} not in the plan (1..{n})")
        out = []
        for s in plan.steps:
            if s.index not in given:
                raise ProgramError(f"no motion given for step {s.index} ({s.description!r})")
            m = given[s.index]
            if isinstance(m, StepMotion):
                m = m.to_dict()
            check_keys(m, f"step {s.index} reply", (),
                       ("step", "description", "start", "end", "targets", "oscillations"))
            if "step" in m and as_index(m["step"], "reply step") != s.index:
                raise ProgramError(f"reply for step {s.index} is numbered step {m['step']}")
            out.append(StepMotion(s.index, s.start, s.end, m.get("targets", {}),
                                  m.get("oscillations", ()),
                                  m.get("description") or s.description))
        return cls(tuple(out), robot=robot, action=plan.action)

    def validate(self, profile: Any) -> MotionProgram:
        """This program checked against ``profile`` (a :class:`crisp.profile.RobotProfile`).

        Unknown joints (and frequencies above :data:`MAX_OSCILLATION_HZ`) raise one
        :class:`ProgramError` listing every problem and the known joints. Targets
        outside the limits are clipped; an oscillation whose target ± amplitude
        leaves the limits gets the largest amplitude that fits (dropped if none
        does). The centre of an oscillation on an untargeted joint is its value
        after the previous steps, starting from ``profile.defaults``. Every change
        is appended to ``clipped``.
        """
        known = profile.joint_names
        problems = []
        for s in self.steps:
            for name in dict.fromkeys([*s.targets, *(o.joint for o in s.oscillations)]):
                if name not in known:
                    problems.append(_unknown_joint(s.step, name, profile))
            for o in s.oscillations:
                hz = o.frequency(s.duration)
                if hz > MAX_OSCILLATION_HZ + 1e-9:
                    problems.append(
                        f"step {s.step}: oscillation of {o.joint!r} runs at {hz:.3g} Hz "
                        f"({o.half_cycles(s.duration) / 2:g} cycles in {fmt(s.duration)} s); "
                        f"at most {MAX_OSCILLATION_HZ:g} Hz: use fewer cycles or a longer step")
        if problems:
            raise ProgramError("; ".join(problems) + "; known joints: " + ", ".join(known))
        pose = dict(profile.defaults)
        clips: list[Clip] = []
        steps = []
        for s in self.steps:
            targets = {}
            for name, v in s.targets.items():
                targets[name] = profile.joint(name).clip(v)
                if targets[name] != v:
                    clips.append(Clip(s.step, name, v, targets[name], "target"))
            oscs = []
            for o in s.oscillations:
                j = profile.joint(o.joint)
                centre = targets.get(o.joint, pose[o.joint])
                room = max(0.0, min(centre - j.lower, j.upper - centre))
                if o.amplitude <= room:
                    oscs.append(o)
                    continue
                fit = room if room > 1e-9 * j.half_range else 0.0
                clips.append(Clip(s.step, o.joint, o.amplitude, fit, "amplitude"))
                if fit > 0:
                    oscs.append(attrs.evolve(o, amplitude=fit))
            pose.update(targets)
            steps.append(attrs.evolve(s, targets=targets, oscillations=tuple(oscs)))
        return attrs.evolve(self, steps=tuple(steps), clipped=self.clipped + tuple(clips),
                            robot=self.robot or profile.robot)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"robot": self.robot, "action": self.action,
                               "steps": [s.to_dict() for s in self.steps]}
        if self.clipped:
            out["clipped"] = [c.to_dict() for c in self.clipped]
        return out

    @classmethod
    def from_dict(cls, data: Any) -> MotionProgram:
        check_keys(data, "program", ("steps",), ("robot", "action", "clipped"))
        for key in ("robot", "action"):
            if not isinstance(data.get(key, ""), str):
                raise ProgramError(f"program {key!r} must be text, got {data[key]!r}")
        for key in ("steps", "clipped"):
            if not isinstance(data.get(key, []), list):
                raise ProgramError(f"program {key!r} must be a list")
        return cls(tuple(StepMotion.from_dict(s) for s in data["steps"]),
                   tuple(Clip.from_dict(c) for c in data.get("clipped", [])),
                   data.get("robot", ""), data.get("action", ""))

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    @classmethod
    def from_json(cls, text: str, source: str = "program") -> MotionProgram:
        return cls.from_dict(loads(text, source))

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the program JSON file atomically."""
        write_text_atomic(path, self.to_json() + "\n")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> MotionProgram:
        """Read a program JSON file; every error names the file."""
        where = f"program file {os.fspath(path)}"
        try:
            with open(path, encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            raise ProgramError(f"{where}: cannot read it ({e.strerror or e})") from None
        data = loads(text, where)
        try:
            return cls.from_dict(data)
        except ProgramError as e:
            raise ProgramError(f"{where}: {e}") from None
