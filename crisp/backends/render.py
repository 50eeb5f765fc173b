"""Offscreen MuJoCo rendering with deliberate quality presets.

On CPU (Mesa llvmpipe) MuJoCo's defaults (4x MSAA, 4096 shadow map, reflections) cost
~210 ms per G1 frame at 480x360; the presets trade that for speed where it does not matter.

>>> from crisp.robot import Robot
>>> with Renderer(Robot.load("tabletop"), RenderSettings.preset("video")) as r:
...     image = r.render(r.robot.qpos(), r.observer)
>>> image.shape
(360, 480, 3)
"""

from __future__ import annotations

import copy

import attrs
import mujoco
import numpy as np

from crisp.backends.camera import OBSERVER_ELEVATION, CameraView, fit_view, front_azimuth
from crisp.errors import RenderError, UnknownNameError
from crisp.resource import Resource

#: Groups whose joints set the observer's framing (their reach must stay in view).
_REACH_PARTS = ("arm", "head", "waist", "torso", "gripper")


@attrs.frozen
class RenderSettings:
    """How images are rendered.

    Attributes:
        width, height: image size in pixels.
        shadows: cast shadows (they help a critic judge depth).
        shadow_size: shadow map resolution.
        offsamples: multisampling of the offscreen buffer (0 = none).
        reflections: floor reflections.
    """

    width: int = attrs.field(default=480, validator=attrs.validators.ge(16))
    height: int = attrs.field(default=360, validator=attrs.validators.ge(16))
    shadows: bool = True
    shadow_size: int = 1024
    offsamples: int = 0
    reflections: bool = False

    @classmethod
    def preset(cls, name: str, width: int = 480, height: int = 360) -> RenderSettings:
        """``critic`` (images a model sees: shadows), ``video`` (fast), ``mujoco-default``."""
        presets = {
            "critic": cls(width, height, shadows=True, shadow_size=1024, offsamples=0),
            "video": cls(width, height, shadows=False, offsamples=0, reflections=False),
            "mujoco-default": cls(width, height, shadows=True, shadow_size=4096, offsamples=4,
                                  reflections=True),
        }
        if name not in presets:
            raise UnknownNameError(f"render preset {name!r} unknown; known: {', '.join(presets)}")
        return presets[name]

    @property
    def aspect(self) -> float:
        return self.width / self.height


def observer_view(robot, aspect: float) -> CameraView:
    """The person's view: facing the robot's front, fitted to the robot and its reach.

    Besides the default pose and each upper-body joint alone at ±50 %, the frame holds a
    sphere of each arm's (and the head's) length around its first joint, so a raised,
    bent arm waving above the head stays in view.
    """
    model, profile = robot.model, robot.profile
    from crisp.posing import geom_points, robot_points

    data = mujoco.MjData(model)
    poses = [{}]
    for j in profile.joints:
        if any(part in j.group for part in _REACH_PARTS):
            low, _, high = j.samples(0.5)
            poses += [{j.name: low}, {j.name: high}]
    points = []
    for values in poses:
        data.qpos[:] = robot.qpos(values)
        mujoco.mj_kinematics(model, data)
        points.append(robot_points(model, data, profile.base_body))
    data.qpos[:] = robot.qpos()
    mujoco.mj_kinematics(model, data)
    directions = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], float)
    for group, names in profile.groups.items():
        if "arm" not in group and "head" not in group:
            continue
        body = profile.joint(names[0]).body
        origin = data.xpos[model.body(body).id].copy()
        reach = np.concatenate([geom_points(model, data, g) for g in subtree_geoms(model, [body])]
                               or [origin[None]])
        radius = float(np.linalg.norm(reach - origin, axis=1).max())
        points.append(origin + radius * directions)
    azimuth = front_azimuth(model, data, profile.base_body)
    return fit_view(np.concatenate(points), azimuth=azimuth, elevation=OBSERVER_ELEVATION,
                    fovy_deg=float(model.vis.global_.fovy), aspect=aspect, margin=1.05)


def subtree_geoms(model: mujoco.MjModel, body_names: list[str]) -> list[int]:
    """Geoms on the given bodies and all their descendants."""
    roots = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in body_names}
    inside = set()
    for b in range(model.nbody):
        a = b
        while a > 0:
            if a in roots:
                inside.add(b)
                break
            a = int(model.body_parentid[a])
    return [g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in inside]


def zoom_view(robot, body_names: list[str], poses: list[dict[str, float]], aspect: float,
              observer: CameraView) -> CameraView:
    """A close view from the observer's direction, fitted to the moved subtrees in all poses."""
    from crisp.posing import geom_points

    model = robot.model
    data = mujoco.MjData(model)
    geoms = subtree_geoms(model, body_names)
    points = []
    for values in poses or [{}]:
        data.qpos[:] = robot.qpos(values)
        mujoco.mj_kinematics(model, data)
        points += [geom_points(model, data, g) for g in geoms]
    if not points:
        return observer
    return fit_view(np.concatenate(points), azimuth=observer.azimuth,
                    elevation=observer.elevation, fovy_deg=float(model.vis.global_.fovy),
                    aspect=aspect, margin=1.25, min_extent=0.06)


class Renderer(Resource):
    """Owns a MuJoCo offscreen context for one robot; use as a context manager.

    The robot's model is copied so that quality settings never leak into the caller's model.
    """

    def __init__(self, robot, settings: RenderSettings | None = None) -> None:
        self._renderer = None
        self.robot = robot
        self.settings = settings or RenderSettings.preset("critic")
        model = copy.copy(robot.model)
        s = self.settings
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), s.width)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), s.height)
        model.vis.quality.shadowsize = s.shadow_size
        model.vis.quality.offsamples = s.offsamples
        self.model = model
        self.data = mujoco.MjData(model)
        try:
            self._renderer = mujoco.Renderer(model, height=s.height, width=s.width)
        except Exception as err:  # EGL/OSMesa setup errors come in several types
            raise RenderError(
                f"offscreen rendering failed ({' '.join(str(err).split())}); on a headless"
                " machine set MUJOCO_GL=egl (or osmesa) before importing mujoco"
            ) from None
        self._camera = mujoco.MjvCamera()
        self._option = mujoco.MjvOption()
        self._observer: CameraView | None = None

    @property
    def observer(self) -> CameraView:
        """The robot's observer view for this image size (fitted on first use)."""
        if self._observer is None:
            self._observer = observer_view(self.robot, self.settings.aspect)
        return self._observer

    def render(self, qpos: np.ndarray, view: CameraView) -> np.ndarray:
        """An RGB image (H, W, 3, uint8) of the robot at ``qpos`` seen from ``view``."""
        if self._renderer is None:
            raise RenderError("renderer is closed; create a new Renderer")
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)  # poses only: no collision or dynamics
        mujoco.mj_camlight(self.model, self.data)
        view.apply(self._camera)
        self._renderer.update_scene(self.data, camera=self._camera, scene_option=self._option)
        scene = self._renderer.scene
        scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.settings.shadows
        scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = self.settings.reflections
        return self._renderer.render().copy()

    def close(self) -> None:
        renderer, self._renderer = getattr(self, "_renderer", None), None
        if renderer is not None:
            renderer.close()
