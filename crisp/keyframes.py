"""Which moments of a trajectory become images for the critic (paper §III-D, Fig. 5).

A step with a single target pose gets one keyframe at its completion. A step with
continuous motion (any oscillation) gets keyframes where an oscillating joint's
angular velocity is zero: the samples where its sampled velocity changes sign (a
flat run at a turning point, e.g. against a limit, gives its middle sample). For
the ablation M3, :func:`temporal_samples` picks evenly spaced times instead.
Pure numpy: rendering the chosen samples is elsewhere.
"""

from __future__ import annotations

from typing import Any

import attrs
import numpy as np

from crisp.errors import ProgramError
from crisp.motion import MotionProgram, StepMotion
from crisp.records import FrozenMap, as_index, as_number, check_keys
from crisp.trajectory import Trajectory

REASONS = ("step-complete", "turning-point", "temporal-sample")
VELOCITY_TOL = 1e-12
"""Per-sample changes smaller than this count as zero velocity."""


@attrs.frozen
class KeyframeTime:
    """One sample of a trajectory chosen to be rendered for the critic.

    Attributes:
        step: the step number the keyframe shows.
        time: the sample's time in seconds.
        sample_index: index into the trajectory's samples.
        reason: ``"step-complete"``, ``"turning-point"`` or ``"temporal-sample"``.
        joints: the joints the step moves (targets and oscillations).
        values: {joint: value} of those joints at the sample.

    >>> KeyframeTime(1, 1.0, 60, "step-complete", ("a",), {"a": 0.5}).values["a"]
    0.5
    """

    step: int = attrs.field(converter=lambda v: as_index(v, "keyframe step"))
    time: float = attrs.field(converter=lambda v: as_number(v, "keyframe time"))
    sample_index: int = attrs.field(validator=attrs.validators.instance_of(int))
    reason: str = attrs.field(validator=attrs.validators.in_(REASONS))
    joints: tuple[str, ...] = attrs.field(default=(), converter=tuple)
    values: FrozenMap = attrs.field(factory=FrozenMap, converter=FrozenMap)

    def to_dict(self) -> dict[str, Any]:
        return {"step": self.step, "time": self.time, "sample_index": self.sample_index,
                "reason": self.reason, "joints": list(self.joints), "values": dict(self.values)}

    @classmethod
    def from_dict(cls, data: Any) -> KeyframeTime:
        check_keys(data, "keyframe", ("step", "time", "sample_index", "reason"),
                   ("joints", "values"))
        return cls(data["step"], data["time"], data["sample_index"], data["reason"],
                   data.get("joints", ()), data.get("values", {}))


def _samples(trajectory: Trajectory, step: StepMotion) -> np.ndarray:
    idx = trajectory.samples_of(step.step)
    if len(idx) == 0:
        raise ProgramError(
            f"trajectory has no samples for step {step.step}; "
            "was it made from this program (program_to_trajectory)?"
        )
    return idx


def _keyframe(trajectory: Trajectory, step: StepMotion, i: int, reason: str) -> KeyframeTime:
    joints = tuple(j for j in step.joints if j in trajectory.joint_names)
    values = {j: float(trajectory.values[i, trajectory.column(j)]) for j in joints}
    return KeyframeTime(step.step, float(trajectory.times[i]), int(i), reason, joints, values)


def turning_samples(x: np.ndarray, first: int, last: int, tol: float = VELOCITY_TOL) -> list[int]:
    """Samples in (first, last) where the sampled velocity of ``x`` changes sign.

    Velocity between samples i and i+1 is ``x[i+1] - x[i]`` (its sign is all that
    matters); changes below ``tol`` are zero. A turning point preceded and followed
    by flat samples is reported as the middle of the flat run.
    """
    d = np.diff(x[first : last + 1])
    sign = np.where(np.abs(d) > tol, np.sign(d), 0.0)
    out = []
    prev = None  # (interval index, sign) of the last nonzero velocity
    for k, sg in enumerate(sign):
        if sg == 0:
            continue
        if prev is not None and sg != prev[1]:
            out.append(first + (prev[0] + 1 + k) // 2)
        prev = (k, sg)
    return out


def _spread(items: list[int], n: int) -> list[int]:
    """``n`` consecutive turning points from the middle of the step: consecutive ones
    alternate between the gesture's two extremes, which is what a critic needs to see
    (evenly spaced picks of 6 alternating points give +, +, -, -)."""
    if len(items) <= n:
        return items
    start = (len(items) - n) // 2
    return items[start:start + n]


def select_keyframes(
    trajectory: Trajectory, program: MotionProgram, max_per_step: int = 4
) -> tuple[KeyframeTime, ...]:
    """Keyframes of every step of ``program`` (see the module doc), in time order.

    A continuous step keeps at most ``max_per_step`` turning points, spread evenly;
    one without any turning point (e.g. a tiny amplitude on a large move) falls back
    to its completion.
    """
    max_per_step = as_index(max_per_step, "max_per_step")
    out: list[KeyframeTime] = []
    for step in program.steps:
        idx = _samples(trajectory, step)
        first, last = int(idx[0]) - 1 if idx[0] > 0 else 0, int(idx[-1])
        turns: set[int] = set()
        for o in step.oscillations:
            x = trajectory.value(o.joint)
            turns.update(turning_samples(x, first, last))
        picked = _spread(sorted(turns), max_per_step)
        if picked:
            out.extend(_keyframe(trajectory, step, i, "turning-point") for i in picked)
        else:
            out.append(_keyframe(trajectory, step, last, "step-complete"))
    return tuple(out)


def _allot(total: int, durations: list[float]) -> list[int]:
    """Split ``total`` images over steps in proportion to their durations."""
    share = np.array(durations) / sum(durations) * total
    counts = np.floor(share).astype(int)
    for i in np.argsort(-(share - counts), kind="stable")[: total - counts.sum()]:
        counts[i] += 1
    return counts.tolist()


def temporal_samples(
    trajectory: Trajectory, program: MotionProgram, per_step: int = 3,
    total: int | None = None,
) -> tuple[KeyframeTime, ...]:
    """Evenly spaced samples per step instead of keyframes (ablation M3).

    Each step with c images gets the samples nearest ``start + T*i/c`` for
    i = 1..c (the last one is the step's completion). With ``total`` the images are
    shared out over the steps in proportion to their durations (a short step may get
    none); otherwise every step gets ``per_step``.
    """
    if total is None:
        counts = [as_index(per_step, "per_step")] * len(program.steps)
    else:
        counts = _allot(as_index(total, "total"), [s.duration for s in program.steps])
    out: list[KeyframeTime] = []
    for step, c in zip(program.steps, counts, strict=True):
        if c == 0:
            continue
        idx = _samples(trajectory, step)
        times = trajectory.times[idx]
        chosen = dict.fromkeys(
            int(idx[np.argmin(np.abs(times - (step.start + step.duration * i / c)))])
            for i in range(1, c + 1)
        )
        out.extend(_keyframe(trajectory, step, i, "temporal-sample") for i in chosen)
    return tuple(out)
