"""`crisp inspect`: the analyzer's outputs for one robot, written to a folder."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import attrs

from crisp.backends.parallel import RenderPool
from crisp.backends.render import RenderSettings
from crisp.fileio import ensure_writable_dir, write_text_atomic
from crisp.profile import RobotProfile
from crisp.robot import Robot
from crisp.visual_dictionary import VisualDictionary, build_visual_dictionary


@attrs.frozen
class InspectReport:
    profile: RobotProfile
    dictionary: VisualDictionary
    out_dir: Path


def joint_table(profile: RobotProfile) -> str:
    """A plain-text table: name, type, range, default, group."""
    rows = [("joint", "type", "range", "default", "group")]
    for j in profile.joints:
        fmt = "{:+.3f}" if j.unit == "m" else "{:+.2f}"
        rng = f"[{fmt.format(j.lower)}, {fmt.format(j.upper)}] {j.unit}"
        rows.append((j.name, j.kind, rng, fmt.format(j.default), j.group))
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    for f in profile.followers:
        lines.append(f"  {f.name} follows {f.leader} (x{f.ratio:g})")
    for u in profile.uncommandable:
        lines.append(f"  {u.name}: not commandable ({u.reason})")
    return "\n".join(lines)


def inspect_robot(
    source,
    out_dir: str | Path,
    *,
    size: tuple[int, int] = (480, 360),
    keyframe: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    workers: int | None = None,
) -> InspectReport:
    """Analyze ``source`` and write robot.json, morphology.txt, joints/*.png, overview.png.

    ``robot.json`` is written last, so its presence means the folder is complete.
    """
    out = ensure_writable_dir(out_dir)
    (out / "robot.json").unlink(missing_ok=True)
    settings = RenderSettings.preset("critic", *size)
    with RenderPool(None, settings, workers=workers) as pool:
        pool.start()  # the workers start up while this process compiles and analyses
        robot = Robot.load(source, keyframe=keyframe)
        pool.attach(robot)
        dictionary = build_visual_dictionary(robot, out, settings=settings, progress=progress,
                                             pool=pool)
    write_text_atomic(out / "morphology.txt", robot.profile.morphology + "\n")
    write_text_atomic(out / "robot.json", robot.profile.to_json() + "\n")
    return InspectReport(robot.profile, dictionary, out)
