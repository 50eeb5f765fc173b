"""RobotProfile: the analyzer's exact picture of what can move and how.

Records only; building a profile from a MuJoCo model is in :mod:`crisp.analysis`.
"""

from __future__ import annotations

import json
import math
from typing import Any

import attrs

from crisp.errors import UnknownNameError, close_matches

JOINT_KINDS = ("hinge", "slide")
LIMIT_SOURCES = ("range", "ctrlrange", "default-span")


def _finite(instance: Any, attribute: attrs.Attribute, value: float) -> None:
    if not math.isfinite(value):
        raise ValueError(f"{attribute.name} must be finite, got {value!r}")


@attrs.frozen
class Joint:
    """One commandable joint of the set J.

    Attributes:
        name: the joint's name in the MJCF.
        kind: ``"hinge"`` or ``"slide"``.
        unit: ``"rad"`` for hinges, ``"m"`` for slides.
        lower: lower limit L_min in ``unit``.
        upper: upper limit L_max in ``unit``.
        default: value in the simulator default pose (inside the limits).
        body: the body this joint moves.
        chain: body names from the robot's root down to ``body``.
        actuator: name of the actuator that drives it (``"actuator#3"`` when unnamed).
        group: body-part group such as ``"left arm"``, ``"head"``, ``"waist"``.
        limit_source: where the limits came from: ``"range"`` (jnt_range),
            ``"ctrlrange"`` (position actuator) or ``"default-span"`` (unlimited joint).
        axis: joint axis in the parent body frame (for humans reading the profile).
    """

    name: str
    kind: str = attrs.field(validator=attrs.validators.in_(JOINT_KINDS))
    unit: str = attrs.field(validator=attrs.validators.in_(("rad", "m")))
    lower: float = attrs.field(converter=float, validator=_finite)
    upper: float = attrs.field(converter=float, validator=_finite)
    default: float = attrs.field(converter=float, validator=_finite)
    body: str
    chain: tuple[str, ...] = attrs.field(converter=tuple)
    actuator: str
    group: str
    limit_source: str = attrs.field(
        default="range", validator=attrs.validators.in_(LIMIT_SOURCES)
    )
    axis: tuple[float, float, float] = attrs.field(
        default=(0.0, 0.0, 1.0), converter=lambda a: tuple(float(x) for x in a)
    )

    def __attrs_post_init__(self) -> None:
        if not self.lower < self.upper:
            raise ValueError(
                f"joint {self.name!r}: lower limit {self.lower} must be below upper {self.upper}"
            )
        if not self.lower - 1e-9 <= self.default <= self.upper + 1e-9:
            raise ValueError(
                f"joint {self.name!r}: default {self.default} outside [{self.lower}, {self.upper}]"
            )

    @property
    def half_range(self) -> float:
        """Half of the joint's span, (upper - lower) / 2."""
        return (self.upper - self.lower) / 2.0

    def clip(self, value: float) -> float:
        """``value`` clipped into [lower, upper]."""
        return min(max(float(value), self.lower), self.upper)

    def samples(self, fraction: float = 0.5) -> tuple[float, float, float]:
        """(minus, default, plus): default ∓/± ``fraction`` of the half-range, clipped."""
        step = fraction * self.half_range
        return (self.clip(self.default - step), self.default, self.clip(self.default + step))


@attrs.frozen
class Follower:
    """A joint tied to a leader by an equality constraint: q = offset + ratio * q_leader.

    Attributes:
        name: the following joint.
        leader: the joint of J it follows (after resolving chains of followers).
        ratio: linear coefficient of the coupling.
        offset: constant term of the coupling.
    """

    name: str
    leader: str
    ratio: float = attrs.field(default=1.0, converter=float)
    offset: float = attrs.field(default=0.0, converter=float)


@attrs.frozen
class Uncommandable:
    """A joint that exists but is not in J, and why (ball joint, unactuated, wheel...)."""

    name: str
    kind: str
    reason: str


@attrs.frozen
class RobotProfile:
    """What the Robot Structure Analyzer knows about one robot.

    Attributes:
        robot: the robot's name (menagerie name, file stem or built-in name).
        source: where it was loaded from (name or path), for the record.
        joints: the joint set J, in model order.
        followers: joints posed from a leader in J.
        uncommandable: joints present but not in J, each with its reason.
        floating_base: whether the robot has a free joint at its root.
        base_body: the root body of the robot.
        base_pose: the free joint's qpos (x y z qw qx qy qz) in the default pose, or empty.
        keyframe: the model keyframe used for the default pose, or ``""``.
        morphology: a text summary in the paper's style.
        warnings: things a user should know (unlimited joints, clipped defaults...).
        model_morphology: an optional model-written summary (the paper's LLM analyzer),
            given the deterministic facts; ``""`` when no model was asked.

    >>> p = RobotProfile(robot="r", source="r.xml", joints=())
    >>> p.joint_names
    ()
    """

    robot: str
    source: str
    joints: tuple[Joint, ...] = attrs.field(converter=tuple)
    followers: tuple[Follower, ...] = attrs.field(default=(), converter=tuple)
    uncommandable: tuple[Uncommandable, ...] = attrs.field(default=(), converter=tuple)
    floating_base: bool = False
    base_body: str = ""
    base_pose: tuple[float, ...] = attrs.field(
        default=(), converter=lambda a: tuple(float(x) for x in a)
    )
    keyframe: str = ""
    morphology: str = ""
    warnings: tuple[str, ...] = attrs.field(default=(), converter=tuple)
    model_morphology: str = ""

    @property
    def summary(self) -> str:
        """The morphology text later stages see: the model-written one when there is one."""
        return self.model_morphology or self.morphology

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the joints in J, in model order."""
        return tuple(j.name for j in self.joints)

    @property
    def groups(self) -> dict[str, tuple[str, ...]]:
        """Joint names per body-part group, groups in first-seen order."""
        out: dict[str, list[str]] = {}
        for j in self.joints:
            out.setdefault(j.group, []).append(j.name)
        return {g: tuple(names) for g, names in out.items()}

    @property
    def defaults(self) -> dict[str, float]:
        """The default pose as {joint: value}."""
        return {j.name: j.default for j in self.joints}

    def joint(self, name: str) -> Joint:
        """The joint called ``name``; an error that lists the known joints otherwise."""
        for j in self.joints:
            if j.name == name:
                return j
        hint = close_matches(name, self.joint_names)
        maybe = f" (did you mean {', '.join(repr(h) for h in hint)}?)" if hint else ""
        raise UnknownNameError(
            f"joint {name!r} not in robot {self.robot!r}{maybe}; known: "
            + ", ".join(self.joint_names)
        )

    def to_dict(self) -> dict[str, Any]:
        return attrs.asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RobotProfile:
        fields = dict(data)
        fields["joints"] = [Joint(**j) for j in data.get("joints", [])]
        fields["followers"] = [Follower(**f) for f in data.get("followers", [])]
        fields["uncommandable"] = [Uncommandable(**u) for u in data.get("uncommandable", [])]
        return cls(**fields)

    @classmethod
    def from_json(cls, text: str) -> RobotProfile:
        return cls.from_dict(json.loads(text))
