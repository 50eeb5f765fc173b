"""A critic that needs no model: self-collisions, joint speed, time pressed against a limit.

It reads the :class:`~crisp.safety.SafetyReport` of the played trajectory and points at the
earliest step where a problem starts, so it can gate a behaviour before any VLM is asked.
"""

from __future__ import annotations

import attrs

from crisp.critics.critic import Critic, Critique, Evaluation, Proposal


def _step_at(plan, time: float) -> int:
    """The plan step running at ``time`` (the last one that started by then)."""
    index = plan.steps[0].index
    for s in plan.steps:
        if s.start <= time + 1e-9:
            index = s.index
    return index


@attrs.frozen
class KinematicCritic(Critic):
    """Flags what a person would see as unsafe or mechanical, without a model.

    Attributes:
        max_speed: peak joint speed allowed, rad/s for hinges (a brisk human wave is ~3-4).
        max_slide_speed: peak speed allowed for slide joints, m/s.
        max_time_at_limit: seconds a joint may stay pressed against a limit.
    """

    max_speed: float = 6.0
    max_slide_speed: float = 0.5
    max_time_at_limit: float = 1.0
    name: str = "kinematic"

    def evaluate(self, evaluation: Evaluation) -> Critique:
        problems: list[tuple[int, str, Proposal]] = []
        safety, plan, profile = evaluation.safety, evaluation.plan, evaluation.profile
        bodies = {j.body: j.name for j in profile.joints}
        for c in safety.collisions:
            k = _step_at(plan, c.start)
            step = evaluation.program.step(k)
            moved = [j for j in step.joints if profile.joint(j).body in (c.body1, c.body2)]
            joint = moved[0] if moved else (step.joints[0] if step.joints else
                                            bodies.get(c.body2, c.body1))
            problems.append((k, f"{c.body1} and {c.body2} collide at {c.start:.2f}-{c.end:.2f} s"
                             f" ({c.max_depth * 1000:.0f} mm deep)",
                             Proposal("adjust", joint, "", "move the part clear of the body")))
        for j in safety.joints:
            joint = profile.joint(j.joint)
            limit = self.max_speed if joint.kind == "hinge" else self.max_slide_speed
            if j.peak_speed > limit:
                k = _first_step_moving(evaluation, j.joint)
                problems.append((k, f"{j.joint} moves at {j.peak_speed:.2f} {joint.unit}/s"
                                 f" (more than {limit:g})",
                                 Proposal("adjust", j.joint, "", "slow it: a smaller change or a"
                                          " longer step")))
            if j.time_at_limit > self.max_time_at_limit:
                k = _first_step_moving(evaluation, j.joint)
                problems.append((k, f"{j.joint} stays at its limit for {j.time_at_limit:.1f} s",
                                 Proposal("adjust", j.joint, "", "back off from the limit")))
        if not problems:
            return Critique(self.name, appropriate=True,
                            findings={"collisions": 0, "checked_joints": len(safety.joints)})
        problems.sort(key=lambda p: p[0])
        first = problems[0][0]
        return Critique(
            self.name, appropriate=False,
            critique="; ".join(text for _, text, _ in problems),
            step=first,
            proposals=tuple(p for k, _, p in problems if k == first),
            findings={"problems": [{"step": k, "problem": text} for k, text, _ in problems]},
        )


def _first_step_moving(evaluation: Evaluation, joint: str) -> int:
    for s in evaluation.program.steps:
        if joint in s.joints:
            return s.step
    return evaluation.program.steps[0].step
