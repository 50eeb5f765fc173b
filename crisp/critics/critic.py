"""The Critic interface (paper §III-D, Motion Evaluator): a verdict on a played behaviour.

A critic receives everything the evaluator may look at (:class:`Evaluation`) and returns a
:class:`Critique`: whether the behaviour is appropriate, the critique text, the earliest
faulty step k* and refinement proposals (Adjust / Delete / Add a joint command). The paper's
social critic is a VLM; :class:`~crisp.critics.kinematic.KinematicCritic` needs no model.
"""

from __future__ import annotations

import abc
from typing import Any

import attrs

ACTIONS = ("adjust", "delete", "add")
DIRECTIONS = ("+", "-", "")


@attrs.frozen
class Proposal:
    """One refinement proposal A_refine for the faulty step.

    Attributes:
        action: ``adjust`` an existing joint command, ``delete`` it, or ``add`` a new one.
        joint: the joint concerned.
        direction: ``+`` or ``-`` (which way to change the value), ``""`` when not known.
        reason: why, in words a person (or the refiner's model) can act on.
    """

    action: str = attrs.field(validator=attrs.validators.in_(ACTIONS))
    joint: str
    direction: str = attrs.field(default="", validator=attrs.validators.in_(DIRECTIONS))
    reason: str = ""


@attrs.frozen
class Critique:
    """A critic's verdict.

    Attributes:
        critic: the critic's name.
        appropriate: True when nothing needs refining.
        critique: the holistic critique ("" when appropriate).
        step: the earliest faulty step k* (1-based), or None.
        proposals: what to change in that step.
        findings: machine-readable details (per check), JSON-able.
    """

    critic: str
    appropriate: bool
    critique: str = ""
    step: int | None = None
    proposals: tuple[Proposal, ...] = attrs.field(
        default=(), converter=lambda ps: tuple(p if isinstance(p, Proposal) else Proposal(**p)
                                               for p in ps))
    findings: dict[str, Any] = attrs.field(factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return attrs.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Critique:
        return cls(**data)


@attrs.frozen(eq=False)
class Evaluation:
    """What a critic is shown of one behaviour.

    Attributes:
        scenario: the situation text.
        profile: the robot's profile.
        plan: the timed plan.
        program: the program that was played.
        trajectory: the sampled joint trajectory.
        visual_log: the keyframe images (full + zoom per keyframe).
        safety: the kinematic safety report of the trajectory.
    """

    scenario: str
    profile: Any
    plan: Any
    program: Any
    trajectory: Any
    visual_log: Any
    safety: Any


class Critic(abc.ABC):
    """Judges a behaviour. Subclasses implement :meth:`evaluate`.

    >>> class AlwaysHappy(Critic):
    ...     name = "always-happy"
    ...     def evaluate(self, evaluation):
    ...         return Critique(self.name, appropriate=True)
    """

    name: str = "critic"

    @abc.abstractmethod
    def evaluate(self, evaluation: Evaluation) -> Critique:
        """The verdict on ``evaluation``."""

    def __call__(self, evaluation: Evaluation) -> Critique:
        return self.evaluate(evaluation)
