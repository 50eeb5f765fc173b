"""Program -> trajectory: joint values sampled over time for playback and keyframes.

Within a step each targeted joint moves from its value at the step's start to its
target along a minimum-jerk profile ``10u^3 - 15u^4 + 6u^5`` (u = step phase in
[0, 1]), arriving exactly at the step's end. An oscillation adds
``A * sin(pi * h * u)`` with h whole half cycles (see
:meth:`crisp.motion.Oscillation.half_cycles`), zero at both ends of the step.
Joints a step does not command hold; the robot holds before the first step, in
gaps between steps, and for ``hold_s`` after the last one. Values are clipped into
the joint limits as the last operation.

Sample times are the even grid ``linspace(0, duration + hold_s)`` at about
``rate_hz`` plus every step's start and end time (a grid point within 1 µs of a
boundary is replaced by it), so a step's completion is always a sample.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from typing import Any

import attrs
import numpy as np

from crisp.errors import ProgramError
from crisp.fileio import write_text_atomic
from crisp.motion import MotionProgram
from crisp.records import as_number, load_json_file, loads

BOUNDARY_SNAP_S = 1e-6
"""Grid points this close (s) to a step boundary are replaced by the boundary."""


def min_jerk(u: np.ndarray) -> np.ndarray:
    """Minimum-jerk blend 10u³ − 15u⁴ + 6u⁵ for phase ``u`` in [0, 1] (peak slope 1.875)."""
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def _floats(ndim: int) -> Any:
    def conv(value: Any) -> np.ndarray:
        arr = np.array(value, dtype=float)
        if arr.ndim != ndim:
            raise ProgramError(f"trajectory array must have {ndim} dimension(s), got {arr.ndim}")
        arr.setflags(write=False)
        return arr

    return conv


def _ints(value: Any) -> np.ndarray:
    arr = np.array(value, dtype=int).reshape(-1)
    arr.setflags(write=False)
    return arr


@attrs.frozen(eq=False)
class Trajectory:
    """Joint values of the commandable joints J sampled over time (read-only arrays).

    Attributes:
        times: (N,) sample times in seconds, strictly increasing, from 0.
        joint_names: the joints (columns), in the profile's J order.
        values: (N, len(joint_names)) joint values in each joint's unit.
        step_of_sample: (N,) the step each sample belongs to; a step owns the
            samples in (start, end], so its last sample is its completion; 0 marks
            samples in no step (the start pose, gaps, the final hold).
        rate_hz: the nominal sampling rate.

    >>> t = Trajectory([0.0, 1.0], ("a",), [[0.0], [1.0]], [0, 1], 1.0)
    >>> t.at(0.5)
    {'a': 0.5}
    """

    times: np.ndarray = attrs.field(converter=_floats(1))
    joint_names: tuple[str, ...] = attrs.field(converter=tuple)
    values: np.ndarray = attrs.field(converter=_floats(2))
    step_of_sample: np.ndarray = attrs.field(converter=_ints)
    rate_hz: float = attrs.field(converter=lambda v: as_number(v, "trajectory rate_hz"))

    def __attrs_post_init__(self) -> None:
        n = len(self.times)
        if n == 0:
            raise ProgramError("trajectory has no samples")
        if self.values.shape != (n, len(self.joint_names)):
            raise ProgramError(
                f"trajectory values have shape {self.values.shape}, "
                f"expected ({n}, {len(self.joint_names)}) for {n} samples"
            )
        if self.step_of_sample.shape != (n,):
            raise ProgramError(f"trajectory step_of_sample must have {n} entries")
        if n > 1 and not np.all(np.diff(self.times) > 0):
            raise ProgramError("trajectory times must be strictly increasing")
        if not (np.all(np.isfinite(self.times)) and np.all(np.isfinite(self.values))):
            raise ProgramError("trajectory times and values must be finite")
        if self.rate_hz <= 0:
            raise ProgramError(f"trajectory rate_hz must be > 0, got {self.rate_hz}")

    def __len__(self) -> int:
        return len(self.times)

    @property
    def duration(self) -> float:
        """Time of the last sample, in seconds."""
        return float(self.times[-1])

    def column(self, joint: str) -> int:
        """Column index of ``joint``."""
        try:
            return self.joint_names.index(joint)
        except ValueError:
            from crisp.errors import UnknownNameError, close_matches

            hint = close_matches(joint, self.joint_names)
            maybe = f" (did you mean {', '.join(repr(h) for h in hint)}?)" if hint else ""
            raise UnknownNameError(
                f"joint {joint!r} not in the trajectory{maybe}; known: "
                + ", ".join(self.joint_names)
            ) from None

    def value(self, joint: str) -> np.ndarray:
        """The (N,) column of ``joint``."""
        return self.values[:, self.column(joint)]

    def index_at(self, time: float) -> int:
        """Index of the sample nearest ``time``."""
        return int(np.argmin(np.abs(self.times - float(time))))

    def at(self, time: float) -> dict[str, float]:
        """{joint: value} at ``time``, linearly interpolated (clamped to the ends)."""
        t = float(time)
        return {n: float(np.interp(t, self.times, self.values[:, i]))
                for i, n in enumerate(self.joint_names)}

    def samples_of(self, step: int) -> np.ndarray:
        """Indices of the samples step ``step`` owns, in time order."""
        return np.flatnonzero(self.step_of_sample == step)

    def to_dict(self) -> dict[str, Any]:
        return {
            "rate_hz": self.rate_hz, "joint_names": list(self.joint_names),
            "times": self.times.tolist(), "step_of_sample": self.step_of_sample.tolist(),
            "values": self.values.tolist(),
        }

    @classmethod
    def from_dict(cls, data: Any) -> Trajectory:
        keys = ("times", "joint_names", "values", "step_of_sample", "rate_hz")
        if not isinstance(data, Mapping) or set(data) != set(keys):
            raise ProgramError(f"trajectory JSON must be an object with exactly {keys}")
        return cls(**{k: data[k] for k in keys})

    def to_json(self, path: str | os.PathLike[str] | None = None) -> str:
        """The JSON text; also written atomically to ``path`` when given."""
        text = json.dumps(self.to_dict())
        if path is not None:
            write_text_atomic(path, text + "\n")
        return text

    @classmethod
    def from_json(cls, source: str | os.PathLike[str]) -> Trajectory:
        """From JSON text, or from a file path (anything not starting with ``{``)."""
        if isinstance(source, str) and source.lstrip().startswith("{"):
            return cls.from_dict(loads(source, "trajectory"))
        where = f"trajectory file {os.fspath(source)}"
        data = load_json_file(source, "trajectory")
        try:
            return cls.from_dict(data)
        except ProgramError as e:
            raise ProgramError(f"{where}: {e}") from None

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write ``time,<joint>...`` rows (atomically)."""
        lines = [",".join(("time", *self.joint_names))]
        for t, row in zip(self.times, self.values, strict=True):
            lines.append(",".join(repr(float(x)) for x in (t, *row)))
        write_text_atomic(path, "\n".join(lines) + "\n")


def sample_times(program: MotionProgram, rate_hz: float, hold_s: float) -> np.ndarray:
    """The even grid over [0, duration + hold_s] merged with every step boundary."""
    total = program.duration + hold_s
    grid = np.linspace(0.0, total, max(1, round(total * rate_hz)) + 1)
    bounds = np.unique([t for s in program.steps for t in (s.start, s.end)])
    near = np.min(np.abs(grid[:, None] - bounds[None, :]), axis=1) < BOUNDARY_SNAP_S
    return np.unique(np.concatenate([grid[~near], bounds]))


def program_to_trajectory(
    program: MotionProgram,
    profile: Any,
    rate_hz: float = 60.0,
    hold_s: float = 0.5,
    start_pose: Mapping[str, float] | None = None,
) -> Trajectory:
    """Sample ``program`` on ``profile``'s joints (it is validated first, see the module doc).

    ``start_pose`` gives {joint: value} for some joints (clipped into limits);
    the others start at the profile defaults.
    """
    rate_hz = as_number(rate_hz, "rate_hz")
    hold_s = as_number(hold_s, "hold_s")
    if rate_hz <= 0 or hold_s < 0:
        raise ProgramError(f"need rate_hz > 0 and hold_s >= 0, got {rate_hz} and {hold_s}")
    program = program.validate(profile)
    names = profile.joint_names
    col = {n: i for i, n in enumerate(names)}
    current = np.array([j.default for j in profile.joints], dtype=float)
    for name, v in (start_pose or {}).items():
        current[col[profile.joint(name).name]] = profile.joint(name).clip(
            as_number(v, f"start pose value for {name!r}"))
    times = sample_times(program, rate_hz, hold_s)
    values = np.tile(current, (len(times), 1))
    step_of = np.zeros(len(times), dtype=int)
    for s in program.steps:
        inside = (times > s.start) & (times <= s.end)
        step_of[inside] = s.step
        u = (times[inside] - s.start) / s.duration
        m = min_jerk(u)
        for name, target in s.targets.items():
            i = col[name]
            values[inside, i] = current[i] * (1.0 - m) + target * m
        for o in s.oscillations:
            offset = o.amplitude * np.sin(np.pi * o.half_cycles(s.duration) * u)
            offset[u >= 1.0] = 0.0  # exactly zero at the end, not sin(pi*h) ~ 1e-16
            values[inside, col[o.joint]] += offset
        for name, target in s.targets.items():
            current[col[name]] = target
        values[times > s.end] = current
    lower = np.array([j.lower for j in profile.joints])
    upper = np.array([j.upper for j in profile.joints])
    return Trajectory(times, names, np.clip(values, lower, upper), step_of, rate_hz)
