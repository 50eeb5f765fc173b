"""Render many (qpos, view) jobs across cores with a pool of renderer processes.

Workers are *spawned*, not forked: a process that has opened an EGL context (llvmpipe
starts threads) deadlocks in forked children. Each worker loads the parent's compiled model
from an MJB file with the parent's profile (no recompiling, no re-analysis) and keeps one
offscreen context open for
the pool's lifetime, so the start-up cost is paid once per pool.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import sys
import tempfile
import types
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np

from crisp.backends.camera import CameraView
from crisp.backends.render import Renderer, RenderSettings
from crisp.errors import RenderError
from crisp.resource import Resource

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


def _save_robot(robot, folder: str) -> tuple:
    """What a worker needs to rebuild ``robot``: the compiled model as an MJB file (loads in
    ~0.1 s where compiling G1's meshes from XML takes ~0.9 s) and the analyzed profile."""
    import mujoco

    mjb = os.path.join(folder, "model.mjb")
    mujoco.mj_saveModel(robot.model, mjb, None)
    path = str(robot.path) if robot.path is not None else None
    return (mjb, robot.profile.to_json(), robot.name, path)


def _init(recipes, settings: RenderSettings) -> None:
    """Worker start-up: imports first, then wait for the robot (the parent may still be
    compiling it), then open the offscreen context."""
    global _worker_robot
    import mujoco

    from crisp.profile import RobotProfile
    from crisp.robot import Robot

    recipe = recipes.get()
    recipes.put(recipe)  # left for the next worker (a replacement for a dead one, too)
    mjb, profile_json, name, path = recipe
    _worker_robot = Robot(name=name, model=mujoco.MjModel.from_binary_path(mjb),
                          profile=RobotProfile.from_json(profile_json),
                          path=Path(path) if path else None)
    _worker_renderers[settings] = Renderer(_worker_robot, settings)


def _render_chunk(task: tuple[RenderSettings, list[Job]]) -> list[np.ndarray]:
    settings, chunk = task
    if settings not in _worker_renderers:
        _worker_renderers[settings] = Renderer(_worker_robot, settings)
    renderer = _worker_renderers[settings]
    return [renderer.render(q, v) for q, v in chunk]


class RenderPool(Resource):
    """Renders batches of jobs in order, in parallel when there are several cores.

    A resource: call ``close()`` or use it as a context manager. With ``workers=1`` it
    renders in this process and starts nothing. ``settings`` is the default quality; each
    batch may ask for another (workers keep one context per quality).
    """

    def __init__(self, robot, settings: RenderSettings, workers: int | None = None,
                 chunk: int = 6) -> None:
        self.robot = robot  # may be None until attach(): workers can start before the robot
        self._recipes = None
        self.settings = settings
        self.workers = default_workers() if workers is None else max(1, workers)
        self.chunk = chunk
        self._pool = None
        self._warm = False  # the workers have answered once (started up)
        self._tmp: tempfile.TemporaryDirectory | None = None
        self._local: dict[RenderSettings, Renderer] = {}

    def _local_renderer(self, settings: RenderSettings) -> Renderer:
        if settings not in self._local:
            self._local[settings] = Renderer(self.robot, settings)
        return self._local[settings]

    def render(self, jobs: Sequence[Job],
               progress: Callable[[int, int], None] | None = None,
               settings: RenderSettings | None = None) -> list[np.ndarray]:
        """Images for ``jobs`` in order; ``progress(done, total)`` as chunks finish."""
        return list(self.iter_render(jobs, progress, settings))

    def iter_render(self, jobs: Sequence[Job],
                    progress: Callable[[int, int], None] | None = None,
                    settings: RenderSettings | None = None) -> Iterator[np.ndarray]:
        """Images for ``jobs``, yielded in order as soon as they are ready, so the caller
        can compose and write while the workers render on."""
        settings = settings or self.settings
        if self.robot is None:
            raise RenderError("this RenderPool has no robot yet; call attach(robot) first")
        total = len(jobs)
        if self.workers == 1 or total <= self.chunk:
            renderer = self._local_renderer(settings)
            for i, (q, v) in enumerate(jobs):
                image = renderer.render(q, v)
                if progress:
                    progress(i + 1, total)
                yield image
            return
        self.start()
        chunks = [(settings, list(jobs[i:i + self.chunk])) for i in range(0, total, self.chunk)]
        # While fresh workers are still starting (~1 s for G1), this process renders the
        # first chunk itself instead of waiting idle.
        local = chunks[:1] if not self._warm and len(chunks) > 2 else []
        remote = self._pool.imap(_render_chunk, chunks[len(local):])
        done = 0
        for _, chunk_jobs in local:
            renderer = self._local_renderer(settings)
            for q, v in chunk_jobs:
                image = renderer.render(q, v)
                done += 1
                if progress:
                    progress(done, total)
                yield image
        for images in remote:
            self._warm = True
            done += len(images)
            if progress:
                progress(done, total)
            yield from images

    def start(self) -> None:
        """Start the worker processes now (they load the robot while the caller works on);
        ``render`` starts them otherwise. Does nothing with one worker."""
        if self._pool is None and self.workers > 1:
            ctx = mp.get_context("spawn")
            self._recipes = ctx.Queue()
            with _main_module_hidden():
                self._pool = ctx.Pool(self.workers, initializer=_init,
                                      initargs=(self._recipes, self.settings))
            if self.robot is not None:
                self.attach(self.robot)

    def attach(self, robot) -> None:
        """Hand ``robot`` to the workers (started early with ``RenderPool(None, ...)``)."""
        self.robot = robot
        if self._pool is not None and self._tmp is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="crisp-render-")
            self._recipes.put(_save_robot(robot, self._tmp.name))

    def close(self) -> None:
        pool, self._pool = getattr(self, "_pool", None), None
        if pool is not None:
            pool.terminate()
            pool.join()
        tmp, self._tmp = getattr(self, "_tmp", None), None
        if tmp is not None:
            tmp.cleanup()
        local, self._local = getattr(self, "_local", None) or {}, {}
        for renderer in local.values():
            renderer.close()
