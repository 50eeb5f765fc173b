"""The Simulator interface: play a trajectory, render poses.

A backend turns a joint-space :class:`~crisp.trajectory.Trajectory` into full model states
(``Playback``) and renders states from cameras. Everything above it (video, keyframe
capture, the critic's visual log) works through these two methods.
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Sequence

import attrs
import numpy as np

from crisp.backends.camera import CameraView
from crisp.resource import Resource


def _array(value) -> np.ndarray:
    arr = np.array(value, dtype=float)
    arr.setflags(write=False)
    return arr


@attrs.frozen(eq=False)
class Playback:
    """What a simulator did with a trajectory.

    Attributes:
        times: sample times (s), as in the trajectory.
        qpos: (N, nq) full model states at those times.
        mode: ``"kinematic"`` (poses set directly) or ``"physics"`` (actuators tracked them).
        tracking_error: per joint, the largest |actual - commanded| (physics only).
        mean_tracking_error: per joint, the mean |actual - commanded| (physics only).
    """

    times: np.ndarray = attrs.field(converter=_array)
    qpos: np.ndarray = attrs.field(converter=_array)
    mode: str = attrs.field(validator=attrs.validators.in_(("kinematic", "physics")))
    tracking_error: dict[str, float] = attrs.field(factory=dict)
    mean_tracking_error: dict[str, float] = attrs.field(factory=dict)

    def qpos_at(self, time: float) -> np.ndarray:
        """State at the sample nearest ``time``."""
        return self.qpos[int(np.abs(self.times - time).argmin())]

    def report(self) -> dict:
        """A JSON-able summary (tracking lag in physics mode)."""
        out: dict = {"mode": self.mode, "samples": len(self.times)}
        if self.tracking_error:
            worst = max(self.tracking_error, key=self.tracking_error.__getitem__)
            out.update(max_tracking_error=self.tracking_error, mean_tracking_error=self.mean_tracking_error,
                       worst_joint=worst, worst_error=self.tracking_error[worst])
        return out


class Simulator(Resource):
    """Plays trajectories and renders states of one robot.

    Subclasses implement :meth:`play` and :meth:`render`; :meth:`zoom_view` and
    :meth:`close` have defaults.
    """

    robot: object
    observer: CameraView

    @abc.abstractmethod
    def play(self, trajectory, *, physics: bool = False) -> Playback:
        """The model states that realise ``trajectory``."""

    @abc.abstractmethod
    def render(self, qposes: Sequence[np.ndarray], view: CameraView, *, quality: str = "critic",
               progress: Callable[[int, int], None] | None = None) -> list[np.ndarray]:
        """RGB images of each state from ``view``; ``quality`` is a render preset name."""

    def render_jobs(self, jobs: Sequence[tuple[np.ndarray, CameraView]], *, quality: str = "critic",
                    progress: Callable[[int, int], None] | None = None) -> list[np.ndarray]:
        """Images for (state, view) pairs, in order; by default one :meth:`render` per pair."""
        out = []
        for i, (qpos, view) in enumerate(jobs):
            out.extend(self.render([qpos], view, quality=quality))
            if progress:
                progress(i + 1, len(jobs))
        return out

    def zoom_view(self, joints: Sequence[str], poses: Sequence[dict[str, float]]) -> CameraView:
        """A close view of the parts ``joints`` move, fitted over ``poses``."""
        return self.observer

    def close(self) -> None:
        """Release rendering resources (idempotent); nothing to release by default."""
