"""Render many (qpos, view) jobs across cores with a pool of renderer processes.

Workers are *spawned*, not forked: a process that has opened an EGL context (llvmpipe
starts threads) deadlocks in forked children. Each worker reloads the robot from its file
(or unpickles it when it came from an MjModel) and keeps one offscreen context open for
the pool's lifetime, so the start-up cost is paid once per pool.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import sys
import types
from collections.abc import Callable, Sequence

import numpy as np

from crisp.backends.camera import CameraView
from crisp.backends.render import Renderer, RenderSettings

Job = tuple[np.ndarray, CameraView]

_worker_robot = None
_worker_renderers: dict[RenderSettings, Renderer] = {}


def default_workers() -> int:
    """Processes to render with: the usable cores, at most 4."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, min(4, cores or 1))


@contextlib.contextmanager
def _main_module_hidden():
    """Spawned children normally re-run the parent's ``__main__`` script; a flat notebook-
    style script without an ``if __name__ == "__main__"`` guard would then spawn workers
    recursively. The workers need nothing from ``__main__``, so it is hidden while they start."""
    real = sys.modules.get("__main__")
    sys.modules["__main__"] = types.ModuleType("__main__")
    try:
        yield
    finally:
        if real is not None:
            sys.modules["__main__"] = real


def _robot_recipe(robot) -> tuple:
    if robot.path is not None:
        return ("path", str(robot.path), robot.profile.keyframe or None, robot.name)
    return ("pickle", robot)


def _init(recipe: tuple, settings: RenderSettings) -> None:
    global _worker_robot
    from crisp.robot import Robot

    if recipe[0] == "path":
        _, path, keyframe, name = recipe
        _worker_robot = Robot.load(path, keyframe=keyframe, name=name)
    else:
        _worker_robot = recipe[1]
    _worker_renderers[settings] = Renderer(_worker_robot, settings)


def _render_chunk(task: tuple[RenderSettings, list[Job]]) -> list[np.ndarray]:
    settings, chunk = task
    if settings not in _worker_renderers:
        _worker_renderers[settings] = Renderer(_worker_robot, settings)
    renderer = _worker_renderers[settings]
    return [renderer.render(q, v) for q, v in chunk]


class RenderPool:
    """Renders batches of jobs in order, in parallel when there are several cores.

    A resource: call ``close()`` or use it as a context manager. With ``workers=1`` it
    renders in this process and starts nothing. ``settings`` is the default quality; each
    batch may ask for another (workers keep one context per quality).
    """

    def __init__(self, robot, settings: RenderSettings, workers: int | None = None,
                 chunk: int = 6) -> None:
        self.robot = robot
        self.settings = settings
        self.workers = default_workers() if workers is None else max(1, workers)
        self.chunk = chunk
        self._pool = None
        self._local: dict[RenderSettings, Renderer] = {}

    def _local_renderer(self, settings: RenderSettings) -> Renderer:
        if settings not in self._local:
            self._local[settings] = Renderer(self.robot, settings)
        return self._local[settings]

    def render(self, jobs: Sequence[Job],
               progress: Callable[[int, int], None] | None = None,
               settings: RenderSettings | None = None) -> list[np.ndarray]:
        """Images for ``jobs`` in order; ``progress(done, total)`` as chunks finish."""
        settings = settings or self.settings
        total = len(jobs)
        if self.workers == 1 or total <= self.chunk:
            renderer = self._local_renderer(settings)
            out = []
            for i, (q, v) in enumerate(jobs):
                out.append(renderer.render(q, v))
                if progress:
                    progress(i + 1, total)
            return out
        self.start()
        chunks = [(settings, list(jobs[i:i + self.chunk])) for i in range(0, total, self.chunk)]
        results: list[np.ndarray] = []
        for images in self._pool.imap(_render_chunk, chunks):
            results.extend(images)
            if progress:
                progress(len(results), total)
        return results

    def start(self) -> None:
        """Start the worker processes now (they load the robot while the caller works on);
        ``render`` starts them otherwise. Does nothing with one worker."""
        if self._pool is None and self.workers > 1:
            ctx = mp.get_context("spawn")
            recipe = _robot_recipe(self.robot)
            with _main_module_hidden():
                self._pool = ctx.Pool(self.workers, initializer=_init,
                                      initargs=(recipe, self.settings))

    def close(self) -> None:
        pool, self._pool = getattr(self, "_pool", None), None
        if pool is not None:
            pool.terminate()
            pool.join()
        local, self._local = getattr(self, "_local", None) or {}, {}
        for renderer in local.values():
            renderer.close()

    def __enter__(self) -> RenderPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass
