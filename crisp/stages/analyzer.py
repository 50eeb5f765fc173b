"""Robot Structure Analyzer stage (paper §III-A): profile + optional model summary + D_visual.

The profile is deterministic (:mod:`crisp.analysis`); a model, when given, only rewrites the
morphology summary from those facts. Both the summary and the visual dictionary are cached
per robot (keyed on the profile's content), so a second run on a robot costs nothing.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path

import attrs

from crisp.backends.render import RenderSettings
from crisp.backends.vlm import Message, Request, VLMClient
from crisp.fileio import write_json_atomic
from crisp.inspect_cmd import joint_table
from crisp.profile import RobotProfile
from crisp.stages.common import ask_record, prompt
from crisp.visual_dictionary import VisualDictionary, build_visual_dictionary

MORPHOLOGY_SCHEMA = {
    "type": "object",
    "properties": {"morphology": {"type": "string", "minLength": 20}},
    "required": ["morphology"],
}


def default_cache_dir() -> Path:
    """``$CRISP_CACHE_DIR``, else ``~/.cache/crisp``."""
    return Path(os.environ.get("CRISP_CACHE_DIR") or Path.home() / ".cache" / "crisp")


def _key(*parts: str) -> str:
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:20]


@attrs.frozen
class Analyzer:
    """Profiles a robot and renders (or reuses) its visual dictionary.

    Attributes:
        client: model for the optional morphology summary; None keeps the deterministic one.
        cache_dir: where summaries and dictionaries are cached; None disables the cache.
    """

    client: VLMClient | None = None
    cache_dir: Path | None = attrs.field(factory=default_cache_dir)
    max_reasks: int = 2

    def morphology(self, profile: RobotProfile) -> RobotProfile:
        if self.client is None:
            return profile
        cache = None
        if self.cache_dir is not None:
            cache = Path(self.cache_dir) / "morphology" / (
                _key(profile.to_json(), self.client.model) + ".json")
            if cache.exists():
                summary = json.loads(cache.read_text())["morphology"]
                return attrs.evolve(profile, model_morphology=summary)
        text = prompt("analyzer_morphology", robot=profile.robot, morphology=profile.morphology,
                      joint_table=joint_table(profile))
        request = Request("analyzer.morphology", [Message.user(text)], schema=MORPHOLOGY_SCHEMA)
        summary, _ = ask_record(self.client, request, lambda d: d["morphology"].strip(),
                                max_reasks=self.max_reasks)
        if cache is not None:
            write_json_atomic(cache, {"morphology": summary, "model": self.client.model})
        return attrs.evolve(profile, model_morphology=summary)

    def visual_dictionary(self, robot, out_dir: Path, settings: RenderSettings, pool=None,
                          progress=None) -> VisualDictionary:
        """D_visual in ``out_dir`` (copied from the cache when this robot was seen before)."""
        out_dir = Path(out_dir)
        if (out_dir / "visual_dictionary.json").exists():
            return VisualDictionary.load(out_dir / "visual_dictionary.json")
        cached = None
        if self.cache_dir is not None:
            cached = Path(self.cache_dir) / "visual_dictionary" / _key(
                robot.profile.to_json(), json.dumps(attrs.asdict(settings)), _file_stamp(robot))
            if (cached / "visual_dictionary.json").exists():
                return _copy_dictionary(cached, out_dir)
        built = build_visual_dictionary(robot, cached or out_dir, settings=settings, pool=pool,
                                        progress=progress)
        return _copy_dictionary(cached, out_dir) if cached else built

    def __call__(self, robot, out_dir: Path, settings: RenderSettings, pool=None,
                 progress=None) -> tuple[RobotProfile, VisualDictionary]:
        profile = self.morphology(robot.profile)
        dictionary = self.visual_dictionary(robot, out_dir, settings, pool, progress)
        return profile, dictionary


def _file_stamp(robot) -> str:
    """Size and modification time of the robot's file: an edited MJCF (a new colour, a
    moved camera) must not reuse images rendered from the old one."""
    try:
        stat = Path(robot.path).stat()
    except (TypeError, OSError):
        return ""
    return f"{robot.path}:{stat.st_size}:{stat.st_mtime_ns}"


def _copy_dictionary(src: Path, dst: Path) -> VisualDictionary:
    source = VisualDictionary.load(src / "visual_dictionary.json")
    (dst / "joints").mkdir(parents=True, exist_ok=True)
    entries = []
    for e in source.entries:
        target = dst / "joints" / Path(e.image).name
        shutil.copyfile(e.image, target)
        entries.append(attrs.evolve(e, image=str(target)))
    shutil.copyfile(src / "overview.png", dst / "overview.png")
    copy = attrs.evolve(source, entries=tuple(entries))
    copy.save(dst / "visual_dictionary.json")
    return copy
