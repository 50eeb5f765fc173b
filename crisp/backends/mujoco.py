"""MuJoCo backend: kinematic playback by default, physics playback for fixed-base robots.

>>> from crisp.robot import Robot
>>> with MujocoSimulator(Robot.load("tabletop"), workers=1) as sim:
...     sim.observer.azimuth
180.0
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from crisp.analysis import actuator_joints, is_position_actuator
from crisp.backends.camera import CameraView
from crisp.backends.parallel import RenderPool
from crisp.backends.render import RenderSettings, observer_view, zoom_view
from crisp.backends.simulator import Playback, Simulator
from crisp.errors import ProgramError


class MujocoSimulator(Simulator):
    """Plays trajectories on a :class:`~crisp.robot.Robot` and renders them offscreen.

    Args:
        robot: the loaded robot.
        size: (width, height) of every image.
        workers: rendering processes (default: the usable cores, at most 4).
        critic_preset / video_preset: render presets for images a model sees and for video.
    """

    def __init__(self, robot, *, size: tuple[int, int] = (480, 360), workers: int | None = None,
                 critic_preset: str = "critic", video_preset: str = "video") -> None:
        self.robot = robot
        self.presets = {
            "critic": RenderSettings.preset(critic_preset, *size),
            "video": RenderSettings.preset(video_preset, *size),
        }
        self._pool = RenderPool(robot, self.presets["critic"], workers=workers)
        self._pool.start()  # workers load the robot while we analyse and plan
        self.observer = observer_view(robot, size[0] / size[1])

    # -- playback -----------------------------------------------------------------------
    def play(self, trajectory, *, physics: bool = False) -> Playback:
        if physics:
            return self._play_physics(trajectory)
        qpos = [self.robot.qpos(dict(zip(trajectory.joint_names, row, strict=True)))
                for row in trajectory.values]
        return Playback(times=trajectory.times, qpos=np.array(qpos), mode="kinematic")

    def _play_physics(self, trajectory) -> Playback:
        robot, model = self.robot, self.robot.model
        if robot.profile.floating_base:
            raise ProgramError(
                f"physics playback needs a fixed base; robot {robot.name!r} has a floating base"
                " and would fall without a balance controller: use kinematic playback"
            )
        drives = self._position_drives()
        data = mujoco.MjData(model)
        data.qpos[:] = robot.qpos()
        mujoco.mj_forward(model, data)
        names = list(trajectory.joint_names)
        adr = {n: int(model.jnt_qposadr[model.joint(n).id]) for n in names}
        out, errors = [], {n: [] for n in names}
        for t, row in zip(trajectory.times, trajectory.values, strict=True):
            command = dict(zip(names, row, strict=True))
            for a, joint, scale in drives:
                if joint in command:
                    data.ctrl[a] = scale * command[joint]
            while data.time < t - 1e-9:
                mujoco.mj_step(model, data)
            out.append(data.qpos.copy())
            for n in names:
                errors[n].append(abs(float(data.qpos[adr[n]]) - command[n]))
        return Playback(
            times=trajectory.times, qpos=np.array(out), mode="physics",
            tracking_error={n: float(np.max(e)) for n, e in errors.items()},
            mean_tracking_error={n: float(np.mean(e)) for n, e in errors.items()},
        )

    def _position_drives(self) -> list[tuple[int, str, float]]:
        """(actuator id, leader joint, ctrl per unit of joint value) for position actuators."""
        model, profile = self.robot.model, self.robot.profile
        followers = {f.name: f for f in profile.followers}
        drives = []
        for a in range(model.nu):
            joints = actuator_joints(model, a) if is_position_actuator(model, a) else []
            if not joints:
                continue
            names = [model.joint(j).name for j, _ in joints]
            leader = next((followers[n].leader for n in names if n in followers), names[0])
            # ctrl = sum of coef * q over the driven joints, each q = ratio * q_leader
            scale = sum(coef * (followers[n].ratio if n in followers else 1.0)
                        for n, (_, coef) in zip(names, joints, strict=True))
            drives.append((a, leader, scale))
        return drives

    # -- rendering ----------------------------------------------------------------------
    def render(self, qposes: Sequence[np.ndarray], view: CameraView, *, quality: str = "critic",
               progress: Callable[[int, int], None] | None = None) -> list[np.ndarray]:
        if quality not in self.presets:
            raise ProgramError(f"render quality {quality!r} unknown; known: {', '.join(self.presets)}")
        jobs = [(np.asarray(q), view) for q in qposes]
        return self._pool.render(jobs, progress=progress, settings=self.presets[quality])

    def render_jobs(self, jobs: Sequence[tuple[np.ndarray, CameraView]], *, quality: str = "critic",
                    progress: Callable[[int, int], None] | None = None) -> list[np.ndarray]:
        """Images for (state, view) pairs in one batch (different views allowed)."""
        return self._pool.render(list(jobs), progress=progress, settings=self.presets[quality])

    def zoom_view(self, joints: Sequence[str], poses: Sequence[dict[str, float]]) -> CameraView:
        profile = self.robot.profile
        bodies = sorted({profile.joint(j).body for j in joints})
        if not bodies:
            return self.observer
        aspect = self.presets["critic"].aspect
        return zoom_view(self.robot, bodies, list(poses), aspect, self.observer)

    @property
    def pool(self) -> RenderPool:
        """The render workers (shared with the visual dictionary)."""
        return self._pool

    def close(self) -> None:
        pool = getattr(self, "_pool", None)
        if pool is not None:
            pool.close()
