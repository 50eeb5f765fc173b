"""Benchmark of the Robot Structure Analyzer and D_visual on the Unitree G1.

1. Analyzer plus the full G1 visual dictionary, as ``crisp inspect`` runs them
   (``inspect_robot``: render workers start while the robot is compiled and analysed): every
   joint of J, 3 configurations (default, default -/+ 50 % of the half-range), 2 views
   (observer, zoom), 480x360, the ``critic`` preset (shadows on), the default number of
   workers. Goal: <= 10 s (the headline is the first of ``--repeat`` runs). Also measured
   one after the other: ``Robot.load("unitree_g1")``, then the dictionary with a fresh pool.
3. Where the time goes: the same work split into plan (cameras, qpos), pool start (spawned
   workers reload the robot and open a context), render, and compositing + PNG writing.
4. Per-frame cost of the ``critic`` preset vs ``mujoco-default`` (4x MSAA, 4096 shadow map,
   reflections) on G1 at 480x360, in one process.

Run: ``/work/venv/bin/python benchmarks/visual_dictionary.py [--frames 20] [--workers N]``;
writes ``benchmarks/results/visual_dictionary.json``. Needs MENAGERIE_ROOT (the offline
menagerie) and MUJOCO_GL=egl on a headless machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import attrs

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
_SHARED = ROOT.parent / "shared" / "menagerie"
if "MENAGERIE_ROOT" not in os.environ and _SHARED.is_dir():
    os.environ["MENAGERIE_ROOT"] = str(_SHARED)
os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

from crisp.backends.parallel import RenderPool, default_workers  # noqa: E402
from crisp.backends.render import Renderer, RenderSettings, observer_view, zoom_view  # noqa: E402
from crisp.compose import contact_sheet  # noqa: E402
from crisp.fileio import write_png_atomic  # noqa: E402
from crisp.inspect_cmd import inspect_robot  # noqa: E402
from crisp.robot import Robot  # noqa: E402
from crisp.visual_dictionary import SAMPLE_FRACTION, build_visual_dictionary, joint_image  # noqa: E402

ROBOT = "unitree_g1"
WIDTH, HEIGHT = 480, 360
GOAL_S = 10.0


def cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0


def plan_jobs(robot, settings):
    """The dictionary's render jobs, planned exactly as build_visual_dictionary plans them."""
    observer = observer_view(robot, settings.aspect)
    jobs = [(robot.qpos(), observer)]
    plans = []
    for joint in robot.profile.joints:
        values = joint.samples(SAMPLE_FRACTION)
        poses = [{joint.name: v} for v in values]
        zoom = zoom_view(robot, [joint.body], poses, settings.aspect, observer)
        qs = [robot.qpos(p) for p in poses]
        first = len(jobs)
        jobs += [(qs[0], observer), (qs[2], observer)] + [(q, zoom) for q in qs]
        plans.append((joint, values, first))
    return jobs, plans


def breakdown(robot, settings, workers: int, out: Path) -> dict:
    """Plan / pool start / render / compose, measured one after the other."""
    (jobs, plans), t_plan = timed(plan_jobs, robot, settings)
    result = {"plan_s": t_plan, "jobs": len(jobs)}
    if workers > 1:
        pool = RenderPool(robot, settings, workers=workers, chunk=1)
        try:
            # the first call spawns the workers; each reloads G1 and builds its Renderer
            _, t_start = timed(pool.render, jobs[:workers])
            pool.chunk = 6
            result["pool_start_s"] = t_start
            images, t_render = timed(pool.render, jobs)
        finally:
            pool.close()
    else:  # what RenderPool(workers=1) does: one Renderer in this process
        renderer, t_start = timed(Renderer, robot, settings)
        result["local_renderer_init_s"] = t_start
        try:
            images, t_render = timed(lambda: [renderer.render(q, v) for q, v in jobs])
        finally:
            renderer.close()
    result["render_s"] = t_render
    result["render_images_per_s"] = len(jobs) / t_render

    def compose():
        default_full = images[0]
        composites = []
        for joint, values, first in plans:
            minus_full, plus_full, *zooms = images[first:first + 5]
            c = joint_image(joint, values, [minus_full, default_full, plus_full], zooms)
            write_png_atomic(out / "joints" / f"{joint.name}.png", c)
            composites.append(c)
        write_png_atomic(out / "overview.png",
                         contact_sheet(composites, [p[0].name for p in plans], columns=4))

    _, t_compose = timed(compose)
    result["compose_and_write_s"] = t_compose
    return result


def renderer_init(robot, settings) -> dict:
    """What a Renderer costs to open (the pool pays it once per worker)."""
    def open_renderer():
        r = Renderer(robot, settings)
        r.observer  # noqa: B018  (fitted in __init__ or on first use, depending on the version)
        return r

    _, t_observer = timed(observer_view, robot, settings.aspect)
    renderer, t_total = timed(open_renderer)
    renderer.close()
    verts = int(robot.model.nmeshvert)
    return {"renderer_init_with_observer_s": t_total, "observer_view_s": t_observer,
            "observer_view_poses": 1 + 2 * sum(
                1 for j in robot.profile.joints
                if any(p in j.group for p in ("arm", "head", "waist", "torso", "gripper"))),
            "mesh_vertices": verts}


def per_frame(robot, preset: str, frames: int) -> dict:
    settings = RenderSettings.preset(preset, WIDTH, HEIGHT)
    joints = robot.profile.joints
    with Renderer(robot, settings) as r:
        poses = [robot.qpos({joints[i % len(joints)].name: joints[i % len(joints)].samples()[2]})
                 for i in range(frames)]
        for q in poses[:2]:  # warm-up: shader compilation, shadow map allocation
            r.render(q, r.observer)
        times = []
        for q in poses:
            t0 = time.perf_counter()
            r.render(q, r.observer)
            times.append((time.perf_counter() - t0) * 1000)
    return {"preset": preset, "settings": attrs.asdict(settings), "frames": frames,
            "mean_ms": statistics.fmean(times), "median_ms": statistics.median(times),
            "min_ms": min(times), "max_ms": max(times)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=20, help="frames per preset for per-frame ms")
    parser.add_argument("--workers", type=int, default=None, help="render workers (default: crisp's)")
    parser.add_argument("--repeat", type=int, default=3,
                        help="end-to-end dictionary runs (the first is the headline; the machine is shared)")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "visual_dictionary.json"))
    args = parser.parse_args()
    workers = args.workers or default_workers()
    settings = RenderSettings.preset("critic", WIDTH, HEIGHT)
    load_before = os.getloadavg()

    # As a user runs it (`crisp inspect`): workers start while the robot is compiled and
    # analysed, then the dictionary; robot.json, morphology.txt and the images are written.
    inspect_runs: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(max(1, args.repeat)):
            t0 = time.perf_counter()
            inspect_robot(ROBOT, Path(tmp) / f"inspect{i}", size=(WIDTH, HEIGHT), workers=workers)
            inspect_runs.append(time.perf_counter() - t0)
    print(f"inspect (load + dictionary, overlapped): {[round(r, 2) for r in inspect_runs]} s",
          flush=True)

    robot, t_load = timed(Robot.load, ROBOT)
    with tempfile.TemporaryDirectory() as tmp:
        runs: list[float] = []
        for i in range(max(1, args.repeat)):
            calls: list[float] = []
            t0 = time.perf_counter()
            dictionary = build_visual_dictionary(
                robot, Path(tmp) / f"run{i}", settings=settings, workers=workers,
                progress=lambda done, total, c=calls, t=t0: c.append(time.perf_counter() - t))
            runs.append(time.perf_counter() - t0)
            if i == 0:
                first_progress = calls[0] if calls else None
        t_dict = runs[0]
        n_joints = len(dictionary.entries)
        renders = 1 + 5 * n_joints
        print(f"load {t_load:.2f} s, dictionary {t_dict:.2f} s ({renders} renders, {workers} workers)",
              flush=True)
        split = breakdown(robot, settings, workers, Path(tmp) / "split")
    init = renderer_init(robot, settings)
    frames = {p: per_frame(robot, p, args.frames) for p in ("critic", "mujoco-default")}
    total = inspect_runs[0]
    result = {
        "benchmark": "visual_dictionary",
        "robot": ROBOT,
        "goal": {"load_plus_dictionary_s": GOAL_S, "measured_s": total,
                 "measured_as": "first inspect_robot run (load and worker start overlapped)",
                 "met": total <= GOAL_S, "over_by_s": max(0.0, total - GOAL_S)},
        "inspect_runs_s": inspect_runs,
        "sequential_load_plus_dictionary_s": t_load + t_dict,
        "load_s": t_load,
        "dictionary_s": t_dict,
        "dictionary_runs_s": runs,
        "best_load_plus_dictionary_s": t_load + min(runs),
        "load_plus_dictionary_s": t_load + t_dict,
        "joints": n_joints,
        "images_rendered": renders,
        "panels": 6 * n_joints,
        "images_per_s": renders / t_dict,
        "first_progress_s": first_progress,
        "cores": cores(),
        "workers": workers,
        "render_settings": attrs.asdict(settings),
        "breakdown": split,
        "renderer_init": init,
        "per_frame_ms": frames,
        "critic_speedup_vs_mujoco_default": frames["mujoco-default"]["mean_ms"] / frames["critic"]["mean_ms"],
        "mujoco_version": mujoco.__version__,
        "mujoco_gl": os.environ.get("MUJOCO_GL"),
        "python": platform.python_version(),
        "machine": platform.machine(),
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: result[k] for k in ("inspect_runs_s", "load_s", "dictionary_s",
                                            "dictionary_runs_s",
                                            "load_plus_dictionary_s", "images_per_s", "goal")},
                     indent=2))
    print("breakdown", json.dumps(split, indent=2))
    print("renderer_init", json.dumps(init))
    for p, f in frames.items():
        print(f"{p}: {f['mean_ms']:.1f} ms/frame (median {f['median_ms']:.1f})")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
