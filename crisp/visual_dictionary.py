"""D_visual: the visual dictionary of joint range of motion (paper §III-A, Fig. 3).

For every joint of J: the default pose and default ± 50 % of the half-range (clipped),
each as a full-body view and a zoom on the moved subtree, composited into one labelled
image. Every full view uses the robot's one observer camera; the three zooms of a joint
share one camera, so panels compare like with like.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import attrs
import numpy as np

from crisp.backends.camera import CameraView
from crisp.backends.parallel import RenderPool
from crisp.backends.render import RenderSettings, observer_view, zoom_view
from crisp.compose import contact_sheet, grid, label
from crisp.fileio import portable, resolved, write_json_atomic, write_png_atomic
from crisp.profile import Joint

#: Fraction of the half-range shown on either side of the default (the paper's ±50 %).
SAMPLE_FRACTION = 0.5


@attrs.frozen
class VisualEntry:
    """The dictionary image of one joint.

    Attributes:
        joint: the joint's name.
        values: (minus, default, plus) joint values shown, in the joint's unit.
        unit: ``rad`` or ``m``.
        image: path of the composited image (3 columns x full/zoom rows).
        zoom: the camera of the zoom row.
    """

    joint: str
    values: tuple[float, float, float] = attrs.field(converter=lambda v: tuple(float(x) for x in v))
    unit: str
    image: str
    zoom: CameraView = attrs.field(
        converter=lambda z: z if isinstance(z, CameraView) else CameraView(**z)
    )


@attrs.frozen
class VisualDictionary:
    """D_visual for one robot: an image per joint, all from the same observer camera.

    >>> from crisp.robot import Robot
    >>> d = build_visual_dictionary(Robot.load("tabletop"), "dv-doc", workers=1)
    >>> Path(d.entry("head_pan").image).exists()
    True
    """

    robot: str
    observer: CameraView = attrs.field(
        converter=lambda z: z if isinstance(z, CameraView) else CameraView(**z)
    )
    settings: RenderSettings = attrs.field(
        converter=lambda s: s if isinstance(s, RenderSettings) else RenderSettings(**s)
    )
    entries: tuple[VisualEntry, ...] = attrs.field(
        converter=lambda es: tuple(e if isinstance(e, VisualEntry) else VisualEntry(**e) for e in es)
    )

    def entry(self, joint: str) -> VisualEntry:
        for e in self.entries:
            if e.joint == joint:
                return e
        known = ", ".join(e.joint for e in self.entries)
        from crisp.errors import UnknownNameError

        raise UnknownNameError(f"joint {joint!r} has no visual-dictionary image; known: {known}")

    def to_dict(self) -> dict:
        return attrs.asdict(self)

    def save(self, path: str | Path) -> None:
        """Write the index; image paths inside its folder are stored relative to it."""
        data = self.to_dict()
        for e in data["entries"]:
            e["image"] = portable(e["image"], Path(path).parent)
        write_json_atomic(path, data)

    @classmethod
    def load(cls, path: str | Path) -> VisualDictionary:
        data = json.loads(Path(path).read_text())
        for e in data["entries"]:
            e["image"] = resolved(e["image"], Path(path).parent)
        return cls(**data)


def _fmt(value: float, unit: str) -> str:
    return f"{value:+.3f} {unit}" if unit == "m" else f"{value:+.2f} {unit}"


def joint_image(joint: Joint, values: tuple[float, float, float],
                full: list[np.ndarray], zoom: list[np.ndarray]) -> np.ndarray:
    """The labelled 3 x 2 composite of one joint (columns: -50 %, default, +50 %)."""
    tags = (f"-{SAMPLE_FRACTION:.0%}", "default", f"+{SAMPLE_FRACTION:.0%}")
    columns = []
    for tag, value, f_im, z_im in zip(tags, values, full, zoom, strict=True):
        text = f"{joint.name} = {_fmt(value, joint.unit)} ({tag})"
        columns.append(label(np.concatenate([f_im, z_im], axis=0), text))
    body = grid([columns])
    title = (f"{joint.name}  [{joint.group}]  range {_fmt(joint.lower, joint.unit)} .."
             f" {_fmt(joint.upper, joint.unit)}   top: full body, bottom: zoom")
    return label(body, title, band=30, dark=False)


def _jobs(robot, settings: RenderSettings):
    """Render jobs (the default full view once, then per joint: -/+ full, 3 zooms)."""
    observer = observer_view(robot, settings.aspect)
    plans = []
    jobs: list[tuple[np.ndarray, CameraView]] = [(robot.qpos(), observer)]
    for joint in robot.profile.joints:
        values = joint.samples(SAMPLE_FRACTION)
        poses = [{joint.name: v} for v in values]
        zoom = zoom_view(robot, [joint.body], poses, settings.aspect, observer)
        qs = [robot.qpos(p) for p in poses]
        plans.append((joint, values, zoom))
        jobs += [(qs[0], observer), (qs[2], observer)] + [(q, zoom) for q in qs]
    return jobs, plans, observer


def build_visual_dictionary(
    robot,
    out_dir: str | Path,
    *,
    settings: RenderSettings | None = None,
    pool: RenderPool | None = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> VisualDictionary:
    """Render D_visual into ``out_dir/joints/<joint>.png`` and ``out_dir/overview.png``.

    The default-pose full view is the same for every joint, so it is rendered once.
    """
    settings = settings or RenderSettings.preset("critic")
    out = Path(out_dir)
    own_pool = pool is None
    pool = pool or RenderPool(robot, settings, workers=workers)
    entries, composites = [], []
    try:
        pool.start()  # workers start up while the cameras are fitted
        jobs, plans, observer = _jobs(robot, settings)
        images = pool.iter_render(jobs, progress=progress, settings=settings)
        default_full = next(images)
        for joint, values, zoom in plans:  # compose each joint as its 5 images arrive
            minus_full, plus_full, *zooms = (next(images) for _ in range(5))
            composite = joint_image(joint, values, [minus_full, default_full, plus_full], zooms)
            path = write_png_atomic(out / "joints" / f"{joint.name}.png", composite)
            composites.append(composite)
            entries.append(VisualEntry(joint.name, values, joint.unit, str(path), zoom))
    finally:
        if own_pool:
            pool.close()
    sheet = contact_sheet(composites, [e.joint for e in entries], columns=4)
    write_png_atomic(out / "overview.png", sheet)
    dictionary = VisualDictionary(robot.name, observer, settings, entries)
    dictionary.save(out / "visual_dictionary.json")
    return dictionary
