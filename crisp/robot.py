"""Loading a robot: menagerie name, MJCF/URDF path, built-in name, or an MjModel.

>>> robot = Robot.load("tabletop")
>>> "head_pan" in robot.profile.joint_names
True
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

import attrs
import mujoco
import numpy as np

from crisp.analysis import analyze
from crisp.errors import RobotLoadError, UnknownNameError, close_matches
from crisp.posing import posed_qpos, settle_on_floor
from crisp.profile import RobotProfile

#: Robots that ship with crisp: name -> file inside the package.
BUILTIN_ROBOTS: dict[str, str] = {"tabletop": "tabletop.xml"}
#: Paper robots that are not in the menagerie registry, found under MENAGERIE_ROOT by folder.
EXTRA_ROBOTS: dict[str, str] = {"open_duck_mini_v2": "scene_flat_terrain.xml"}


def builtin_path(name: str) -> Path:
    return Path(str(resources.files("crisp.robots").joinpath(BUILTIN_ROBOTS[name])))


def known_robot_names() -> list[tuple[str, str]]:
    """(name, category) for every robot crisp can load by name."""
    import mujoco_menagerie as mm

    rows = [(n, "built-in") for n in BUILTIN_ROBOTS]
    rows += [(r.name, r.category) for r in mm.robots()]
    root = os.environ.get("MENAGERIE_ROOT")
    for name in EXTRA_ROBOTS:
        if root and (Path(root) / name).is_dir():
            rows.append((name, "by path (MENAGERIE_ROOT)"))
    return rows


def _scene_file_in(folder: Path) -> Path:
    """The file to load from a robot folder: a scene (floor, lights) before a bare robot."""
    xmls = sorted(folder.glob("*.xml"), key=lambda p: (len(p.name), p.name))
    scenes = [p for p in xmls if p.name.startswith("scene")]
    if scenes:
        return scenes[0]
    if len(xmls) == 1:
        return xmls[0]
    urdfs = sorted(folder.glob("*.urdf"))
    if not xmls and len(urdfs) == 1:
        return urdfs[0]
    listing = ", ".join(p.name for p in xmls + urdfs) or "no .xml or .urdf files"
    raise RobotLoadError(f"folder {str(folder)!r} holds {listing}; pass the file to load")


def _compile(path: Path) -> mujoco.MjModel:
    if not path.exists():
        raise RobotLoadError(f"robot file {str(path)!r} does not exist")
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as err:
        detail = " ".join(str(err).split())
        hint = ""
        if path.suffix.lower() == ".urdf" and ("mesh" in detail.lower() or "file" in detail.lower()):
            hint = (" (a URDF's meshes must be found: add <mujoco><compiler meshdir=\"...\"/>"
                    "</mujoco> inside <robot> or put the mesh files next to the URDF)")
        raise RobotLoadError(f"MuJoCo could not compile {str(path)!r}: {detail}{hint}") from None


def _resolve(source: str | os.PathLike[str]) -> tuple[str, Path]:
    """(robot name, file to compile) for a name or a path."""
    text = os.fspath(source)
    path = Path(text).expanduser()
    looks_like_path = os.sep in text or path.suffix.lower() in (".xml", ".urdf", ".mjcf")
    if path.exists() or looks_like_path:
        if path.is_dir():
            return path.resolve().name, _scene_file_in(path)
        if not path.exists():
            raise RobotLoadError(f"robot file {text!r} does not exist")
        return path.stem, path
    if text in BUILTIN_ROBOTS:
        return text, builtin_path(text)
    root = os.environ.get("MENAGERIE_ROOT")
    if text in EXTRA_ROBOTS and root and (Path(root) / text).is_dir():
        return text, Path(root) / text / EXTRA_ROBOTS[text]
    import mujoco_menagerie as mm

    try:
        entry = mm.get(text)
    except mm.MenagerieError:
        known = [n for n, _ in known_robot_names()]
        close = close_matches(text, known)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise UnknownNameError(
            f"robot {text!r} is not a file, a built-in or a menagerie name{hint}"
            " (`crisp robots` lists them)"
        ) from None
    try:
        folder = Path(entry.path())
    except mm.MenagerieError as err:
        raise RobotLoadError(
            f"could not fetch menagerie robot {text!r}: {err}; set MENAGERIE_ROOT to a local copy"
        ) from None
    scene = entry.entry(entry.default_scene) if entry.default_scene else entry.entry(None)
    return text, folder / scene.file


@attrs.frozen(eq=False)
class Robot:
    """A compiled robot model together with its analyzed profile.

    Attributes:
        name: the robot's name (menagerie name, file stem or built-in name).
        model: the compiled MuJoCo model (with its scene: floor and lights, when it has one).
        profile: what the analyzer found: joints J, limits, default pose, morphology.
        path: the file it was compiled from, or None for an MjModel passed in.
    """

    name: str
    model: mujoco.MjModel
    profile: RobotProfile
    path: Path | None = None

    @classmethod
    def load(
        cls,
        source: str | os.PathLike[str] | mujoco.MjModel | Robot,
        *,
        keyframe: str | None = None,
        name: str | None = None,
    ) -> Robot:
        """Load a robot by menagerie name, built-in name, MJCF/URDF path, folder or MjModel.

        Args:
            source: ``"unitree_g1"``, ``"tabletop"``, ``"path/to/robot.xml"``, a robot folder,
                or a compiled ``mujoco.MjModel``.
            keyframe: keyframe for the default pose (else ``home``/``stand``, else qpos0).
            name: override the robot's name in records.
        """
        if isinstance(source, Robot):
            return source
        if isinstance(source, mujoco.MjModel):
            robot_name, path, model = name or "model", None, source
            label = "<MjModel>"
        else:
            robot_name, path = _resolve(source)
            robot_name = name or robot_name
            model = _compile(path)
            label = os.fspath(source)
        profile = analyze(model, robot=robot_name, source=label, keyframe=keyframe)
        profile = settle_on_floor(model, profile)
        return cls(name=robot_name, model=model, profile=profile, path=path)

    def qpos(self, values: dict[str, float] | None = None) -> np.ndarray:
        """Full qpos for the default pose with ``values`` ({joint: value}) applied."""
        return posed_qpos(self.model, self.profile, values or {})
