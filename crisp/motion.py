"""Plans and motion programs: what the robot does, step by step, in joint values.

A :class:`Plan` is the Robot Behavior Generator's output (paper §III-B): an action
text and timed step descriptions. A :class:`MotionProgram` is the Joint Code
Generator's output (§III-C): for every step k the joint commands
C_k = {(j*, v*), ...} plus optional oscillations (waves, nods) about those targets.
Checking a program against a robot (unknown joints, limits) is
:meth:`MotionProgram.validate`. The step records live in :mod:`crisp.step_motion`, the
plan records in :mod:`crisp.plan` (both re-exported here); :mod:`crisp.schema` builds the
JSON Schemas of the replies from them.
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
    FrozenMap,
    as_index,
    check_keys,
    check_timeline,
    fmt,
    load_json_file,
    loads,
)
from crisp.step_motion import Clip, Oscillation, StepMotion

__all__ = ["Clip", "FrozenMap", "MotionProgram", "Oscillation", "Plan", "Step", "StepMotion"]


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
        data = load_json_file(path, "program")
        try:
            return cls.from_dict(data)
        except ProgramError as e:
            raise ProgramError(f"{where}: {e}") from None
