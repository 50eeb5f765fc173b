"""Render many (qpos, view) jobs across cores with a pool of renderer processes.

Workers are *spawned*, not forked: a process that has opened an EGL context (llvmpipe
starts threads) deadlocks in forked children. Each worker reloads the robot from its file
(or unpickles it when it came from an MjModel) and keeps one offscreen context open for
the pool's lifetime, so the start-up cost is paid once per pool.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Sequence

import numpy as np

from crisp.backends.camera import CameraView
from crisp.backends.render import Renderer, RenderSettings

Job = tuple[np.ndarray, CameraView]

_worker_renderer: Renderer | None = None


def default_workers() -> int:
    """Processes to render with: the usable cores, at most 4."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, min(4, cores or 1))


def _robot_recipe(robot) -> tuple:
    if robot.path is not None:
        return ("path", str(robot.path), robot.profile.keyframe or None, robot.name)
    return ("pickle", robot)


def _init(recipe: tuple, settings: RenderSettings) -> None:
    global _worker_renderer
    from crisp.robot import Robot

    if recipe[0] == "path":
        _, path, keyframe, name = recipe
        robot = Robot.load(path, keyframe=keyframe, name=name)
    else:
        robot = recipe[1]
    _worker_renderer = Renderer(robot, settings)


def _render_chunk(chunk: list[Job]) -> list[np.ndarray]:
    assert _worker_renderer is not None
    return [_worker_renderer.render(q, v) for q, v in chunk]


class RenderPool:
    """Renders batches of jobs in order, in parallel when there are several cores.

    A resource: call ``close()`` or use it as a context manager. With ``workers=1`` it
    renders in this process and starts nothing.
    """

    def __init__(self, robot, settings: RenderSettings, workers: int | None = None,
                 chunk: int = 6) -> None:
        self.robot = robot
        self.settings = settings
        self.workers = default_workers() if workers is None else max(1, workers)
        self.chunk = chunk
        self._pool = None
        self._local: Renderer | None = None

    def _local_renderer(self) -> Renderer:
        if self._local is None:
            self._local = Renderer(self.robot, self.settings)
        return self._local

    def render(self, jobs: Sequence[Job],
               progress: Callable[[int, int], None] | None = None) -> list[np.ndarray]:
        """Images for ``jobs`` in order; ``progress(done, total)`` as chunks finish."""
        total = len(jobs)
        if self.workers == 1 or total <= self.chunk:
            renderer = self._local_renderer()
            out = []
            for i, (q, v) in enumerate(jobs):
                out.append(renderer.render(q, v))
                if progress:
                    progress(i + 1, total)
            return out
        if self._pool is None:
            ctx = mp.get_context("spawn")
            self._pool = ctx.Pool(self.workers, initializer=_init,
                                  initargs=(_robot_recipe(self.robot), self.settings))
        chunks = [list(jobs[i:i + self.chunk]) for i in range(0, total, self.chunk)]
        results: list[np.ndarray] = []
        for images in self._pool.imap(_render_chunk, chunks):
            results.extend(images)
            if progress:
                progress(len(results), total)
        return results

    def close(self) -> None:
        pool, self._pool = getattr(self, "_pool", None), None
        if pool is not None:
            pool.terminate()
            pool.join()
        local, self._local = getattr(self, "_local", None), None
        if local is not None:
            local.close()

    def __enter__(self) -> RenderPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass
