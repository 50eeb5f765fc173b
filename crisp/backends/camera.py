"""Cameras that frame themselves: an observer facing the robot, and zooms on moved parts.

A view is a MuJoCo free camera (lookat, distance, azimuth, elevation) fitted so that a set of
world points fills the image with a margin, whatever the robot's size.
"""

from __future__ import annotations

import math

import attrs
import mujoco
import numpy as np

#: Closest distance (m) from the camera at which a framed point may lie (near clipping).
NEAR_M = 0.05
#: Elevation of the observer: a person standing in front, looking slightly down.
OBSERVER_ELEVATION = -12.0


@attrs.frozen
class CameraView:
    """A free-camera placement.

    Attributes:
        lookat: the point the camera looks at (world, m).
        distance: distance from lookat to the camera (m).
        azimuth: degrees; 180 looks along -x, i.e. at a robot facing +x.
        elevation: degrees; negative looks down.
    """

    lookat: tuple[float, float, float] = attrs.field(converter=lambda v: tuple(float(x) for x in v))
    distance: float = attrs.field(converter=float)
    azimuth: float = attrs.field(converter=float)
    elevation: float = attrs.field(converter=float)

    def apply(self, cam: mujoco.MjvCamera) -> None:
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = self.lookat
        cam.distance = self.distance
        cam.azimuth = self.azimuth
        cam.elevation = self.elevation

    def position(self) -> np.ndarray:
        """The camera's world position."""
        return np.asarray(self.lookat) - self.distance * _forward(self.azimuth, self.elevation)

    def project(self, point: np.ndarray, fovy_deg: float, width: int, height: int) -> tuple[float, float]:
        """Pixel (column, row) of a world point seen from this view."""
        fwd = _forward(self.azimuth, self.elevation)
        right, up = _right_up(fwd)
        rel = np.asarray(point) - self.position()
        depth = float(rel @ fwd)
        f = (height / 2) / math.tan(math.radians(fovy_deg) / 2)
        col = width / 2 + f * float(rel @ right) / depth
        row = height / 2 - f * float(rel @ up) / depth
        return col, row


def _forward(azimuth: float, elevation: float) -> np.ndarray:
    az, el = math.radians(azimuth), math.radians(elevation)
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def _right_up(fwd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return right, np.cross(right, fwd)


def fit_view(
    points: np.ndarray,
    *,
    azimuth: float,
    elevation: float,
    fovy_deg: float,
    aspect: float,
    margin: float = 1.12,
    min_extent: float = 0.0,
) -> CameraView:
    """The view from (azimuth, elevation) at which all ``points`` fit the frame.

    Args:
        points: (N, 3) world points to keep in view.
        fovy_deg: the model's vertical field of view (``model.vis.global_.fovy``).
        aspect: width / height of the image.
        margin: >1 leaves room around the points.
        min_extent: smallest half-size (m) to frame, so tiny parts are not magnified absurdly.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    center = (pts.min(axis=0) + pts.max(axis=0)) / 2
    fwd = _forward(azimuth, elevation)
    right, up = _right_up(fwd)
    rel = pts - center
    x, y, depth = rel @ right, rel @ up, rel @ fwd
    tan_v = math.tan(math.radians(fovy_deg) / 2)
    tan_h = tan_v * aspect
    # a point at depth z beyond lookat is (distance + z) from the camera along its axis;
    # it is in frame when |y| * margin <= (distance + z) * tan
    need_v = np.abs(y) * margin / tan_v - depth
    need_h = np.abs(x) * margin / tan_h - depth
    # and it must lie in front of the camera, past the near clipping plane
    need_front = NEAR_M - depth
    distance = float(max(need_v.max(), need_h.max(), need_front.max(),
                         min_extent * margin / tan_v, 0.05))
    return CameraView(lookat=center, distance=distance, azimuth=azimuth, elevation=elevation)


def front_azimuth(model: mujoco.MjModel, data: mujoco.MjData, root_body: str) -> float:
    """Azimuth of a camera facing the robot's front (+x of its root body, REP-103)."""
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, root_body)
    x_axis = data.xmat[b].reshape(3, 3)[:, 0]
    yaw = math.degrees(math.atan2(x_axis[1], x_axis[0]))
    return (yaw + 180.0) % 360.0
