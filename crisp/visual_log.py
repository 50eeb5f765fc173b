"""The visual log V the critic sees (paper §III-D): keyframe images per step.

Keyframes (full view + zoom on the parts the step moves) by default; the ablations swap in
temporally-sampled images (M3) or drop the zoom (M4).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from crisp.compose import grid, label, thumbnail
from crisp.fileio import portable, resolved, write_json_atomic, write_png_atomic
from crisp.keyframes import KeyframeTime, select_keyframes, temporal_samples

MODES = ("keyframes", "temporal")


@attrs.frozen
class Keyframe:
    """One captured moment of a behaviour.

    Attributes:
        step: the plan step it belongs to (1-based).
        time: seconds from the start of the behaviour.
        reason: ``step-complete``, ``turning-point`` or ``temporal-sample``.
        joints: the joints moved in that step.
        values: joint values at that time (all of J).
        full: path of the full-body image.
        zoom: path of the zoom image, or ``""`` without zoom.
    """

    step: int
    time: float
    reason: str
    joints: tuple[str, ...] = attrs.field(converter=tuple)
    values: dict[str, float]
    full: str
    zoom: str = ""

    @property
    def images(self) -> tuple[str, ...]:
        return (self.full, self.zoom) if self.zoom else (self.full,)


@attrs.frozen
class VisualLog:
    """Keyframes of one behaviour, in time order.

    Attributes:
        mode: ``keyframes`` (the paper) or ``temporal`` (ablation M3).
        zoom: whether zoom views were captured (False for ablation M4).
        keyframes: the captured moments.
        strip: path of ``keyframes.png``, a strip per step.
    """

    mode: str = attrs.field(validator=attrs.validators.in_(MODES))
    zoom: bool
    keyframes: tuple[Keyframe, ...] = attrs.field(
        converter=lambda ks: tuple(k if isinstance(k, Keyframe) else Keyframe(**k) for k in ks)
    )
    strip: str = ""

    def for_step(self, step: int) -> tuple[Keyframe, ...]:
        return tuple(k for k in self.keyframes if k.step == step)

    @property
    def image_paths(self) -> tuple[str, ...]:
        """Every image, in the order a critic is shown them."""
        return tuple(p for k in self.keyframes for p in k.images)

    def per_step(self) -> dict[int, int]:
        out: dict[int, int] = {}
        for k in self.keyframes:
            out[k.step] = out.get(k.step, 0) + 1
        return out

    def to_dict(self) -> dict[str, Any]:
        return attrs.asdict(self)

    def save(self, path: str | Path) -> None:
        """Write the log; image paths inside its folder are stored relative to it."""
        folder = Path(path).parent
        data = self.to_dict()
        for k in data["keyframes"]:
            k["full"], k["zoom"] = portable(k["full"], folder), portable(k["zoom"], folder)
        data["strip"] = portable(data["strip"], folder)
        write_json_atomic(path, data)

    @classmethod
    def load(cls, path: str | Path) -> VisualLog:
        folder = Path(path).parent
        data = json.loads(Path(path).read_text())
        for k in data["keyframes"]:
            k["full"], k["zoom"] = resolved(k["full"], folder), resolved(k["zoom"], folder)
        data["strip"] = resolved(data.get("strip", ""), folder)
        return cls(**data)


def _times(trajectory, program, mode: str, max_per_step: int, per_step: int) -> tuple[KeyframeTime, ...]:
    if mode == "keyframes":
        return select_keyframes(trajectory, program, max_per_step=max_per_step)
    return temporal_samples(trajectory, program, per_step=per_step)


def capture_visual_log(
    simulator,
    playback,
    trajectory,
    program,
    out_dir: str | Path,
    *,
    mode: str = "keyframes",
    zoom: bool = True,
    max_per_step: int = 4,
    temporal_per_step: int = 4,
    progress=None,
) -> VisualLog:
    """Render the keyframes of a played program into ``out_dir`` (``keyframes/`` + strip)."""
    if mode not in MODES:
        from crisp.errors import UnknownNameError

        raise UnknownNameError(f"visual-log mode {mode!r} unknown; known: {', '.join(MODES)}")
    out = Path(out_dir)
    times = _times(trajectory, program, mode, max_per_step, temporal_per_step)
    jobs = []
    zooms = {}
    if zoom:
        for step in sorted({t.step for t in times}):
            moments = [t for t in times if t.step == step]
            joints = sorted({j for t in moments for j in t.joints})
            poses = [dict(zip(trajectory.joint_names, trajectory.values[t.sample_index], strict=True))
                     for t in moments]
            zooms[step] = simulator.zoom_view(joints, poses) if joints else simulator.observer
    for t in times:
        state = playback.qpos[t.sample_index]
        jobs.append((state, simulator.observer))
        if zoom:
            jobs.append((state, zooms[t.step]))
    images = simulator.render_jobs(jobs, quality="critic", progress=progress)
    keyframes, per = [], 2 if zoom else 1
    for i, t in enumerate(times):
        stem = f"step{t.step:02d}_{t.time:06.2f}s"
        full = write_png_atomic(out / "keyframes" / f"{stem}_full.png", images[i * per])
        zoom_path = ""
        if zoom:
            zoom_path = str(write_png_atomic(out / "keyframes" / f"{stem}_zoom.png", images[i * per + 1]))
        values = dict(zip(trajectory.joint_names,
                          (float(v) for v in trajectory.values[t.sample_index]), strict=True))
        keyframes.append(Keyframe(t.step, float(t.time), t.reason, t.joints, values, str(full), zoom_path))
    strip = write_png_atomic(out / "keyframes.png", keyframe_strip(program, keyframes, images, per))
    log = VisualLog(mode=mode, zoom=zoom, keyframes=tuple(keyframes), strip=str(strip))
    log.save(out / "visual_log.json")
    return log


def keyframe_strip(program, keyframes: list[Keyframe], images: list[np.ndarray], per: int,
                   width: int = 240) -> np.ndarray:
    """One row per step: the step's keyframes (full above zoom), labelled with step and time."""
    rows = []
    for step in program.steps:
        cells = []
        for i, k in enumerate(keyframes):
            if k.step != step.step:
                continue
            views = [thumbnail(images[i * per + v], width) for v in range(per)]
            cells.append(label(np.concatenate(views, axis=0), f"t = {k.time:.2f} s ({k.reason})"))
        if not cells:
            continue
        title = f"Step {step.step} ({step.start:g}-{step.end:g} s): {step.description or ''}"
        row = grid([cells])
        if row.shape[1] < 4 * width:  # room for a readable title over a short row
            pad = np.full((row.shape[0], 4 * width - row.shape[1], 3), 255, np.uint8)
            row = np.concatenate([row, pad], axis=1)
        rows.append([label(row, title[:120], dark=False)])
    return grid(rows) if rows else np.full((32, 32, 3), 255, np.uint8)
