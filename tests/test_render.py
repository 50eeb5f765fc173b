"""Offscreen rendering: presets, the Renderer's lifecycle, self-framing cameras, real images."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from conftest import DUCK
from hypothesis import example, given, settings
from hypothesis import strategies as st

from crisp.backends.camera import CameraView, fit_view
from crisp.backends.render import Renderer, RenderSettings, observer_view, subtree_geoms, zoom_view
from crisp.errors import RenderError, UnknownNameError

W, H = 240, 180


def mean_diff(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a.astype(np.int16) - b.astype(np.int16)).mean())


def test_presets():
    critic = RenderSettings.preset("critic")
    assert (critic.width, critic.height, critic.shadows, critic.offsamples) == (480, 360, True, 0)
    default = RenderSettings.preset("mujoco-default", 320, 240)
    assert (default.width, default.height, default.shadow_size, default.offsamples, default.reflections) == (
        320, 240, 4096, 4, True)
    assert not RenderSettings.preset("video").shadows
    with pytest.raises(UnknownNameError) as err:
        RenderSettings.preset("cinematic")
    assert "critic" in str(err.value) and "mujoco-default" in str(err.value)
    with pytest.raises(ValueError):
        RenderSettings(width=8)


def test_renderer_lifecycle(robots):
    robot = robots("tabletop")
    renderer = Renderer(robot, RenderSettings.preset("video", W, H))
    image = renderer.render(robot.qpos(), renderer.observer)
    assert image.shape == (H, W, 3) and image.dtype == np.uint8
    renderer.close()
    renderer.close()  # idempotent
    with pytest.raises(RenderError, match="closed"):
        renderer.render(robot.qpos(), renderer.observer)
    with Renderer(robot, RenderSettings.preset("video", W, H)) as r:
        assert r.render(robot.qpos(), r.observer).std() > 10
    with pytest.raises(RenderError, match="closed"):
        r.render(robot.qpos(), r.observer)
    r.close()


def test_renderer_leaves_the_callers_model_alone(robots):
    robot = robots("tabletop")
    before = (robot.model.vis.quality.shadowsize, robot.model.vis.quality.offsamples)
    with Renderer(robot, RenderSettings.preset("critic", W, H)) as r:
        assert (r.model.vis.quality.shadowsize, r.model.vis.quality.offsamples) == (1024, 0)
        r.render(robot.qpos(), r.observer)
    assert (robot.model.vis.quality.shadowsize, robot.model.vis.quality.offsamples) == before
    assert before == (4096, 4)


def test_render_shows_the_pose(robots):
    robot = robots("tabletop")
    with Renderer(robot, RenderSettings.preset("critic", W, H)) as r:
        rest = r.render(robot.qpos(), r.observer)
        again = r.render(robot.qpos(), r.observer)
        turned = r.render(robot.qpos({"torso_yaw": 1.2}), r.observer)
    assert rest.std() > 20
    assert mean_diff(rest, again) == 0.0  # deterministic
    assert mean_diff(rest, turned) > 2.0


def _mujoco_pixel(renderer: Renderer, point: np.ndarray) -> tuple[float, float]:
    """Where MuJoCo's own (mono, averaged) GL camera puts ``point``, after a render."""
    scene = renderer._renderer.scene
    cam = mujoco.mjv_averageCamera(scene.camera[0], scene.camera[1])
    pos, fwd, up = np.array(cam.pos), np.array(cam.forward), np.array(cam.up)
    right = np.cross(fwd, up)
    rel = point - pos
    z = rel @ fwd
    x = rel @ right / z * cam.frustum_near
    y = rel @ up / z * cam.frustum_near
    h, w = renderer.settings.height, renderer.settings.width
    top = cam.frustum_top
    return w / 2 + x / (top * w / h) * w / 2, h / 2 - y / top * h / 2


def test_project_agrees_with_mujocos_camera(robots):
    robot = robots("tabletop")
    model = robot.model
    fovy = float(model.vis.global_.fovy)
    with Renderer(robot, RenderSettings.preset("video", W, H)) as r:
        hand = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "left_hand")
        zoom = zoom_view(robot, ["left_hand"], [{}], r.settings.aspect, r.observer)
        views = [r.observer, zoom, CameraView((0.1, 0.2, 0.5), 1.7, 135.0, -35.0)]
        for view in views:
            r.render(robot.qpos(), view)
            for point in (r.data.xpos[hand], np.array([0.3, -0.2, 0.1]), np.array([-0.1, 0.25, 0.9])):
                ours = view.project(point, fovy, W, H)
                assert ours == pytest.approx(_mujoco_pixel(r, point), abs=1e-3)


@example(points=[(0.0, 0.0, 0.0), (0.0, 1.0, 0.0), (-1.5, 0.0, 1.5)], azimuth=99.0, elevation=0.0,
         aspect=4 / 3)
@settings(max_examples=60, deadline=None)
@given(
    points=st.lists(st.tuples(*[st.floats(-2, 2, allow_nan=False)] * 3), min_size=1, max_size=20),
    azimuth=st.floats(0, 360), elevation=st.floats(-60, 30),
    aspect=st.sampled_from((4 / 3, 16 / 9, 1.0, 0.75)),
)
def test_fit_view_keeps_every_point_in_frame(points, azimuth, elevation, aspect):
    pts = np.array(points)
    h = 300
    w = int(round(h * aspect))
    view = fit_view(pts, azimuth=azimuth, elevation=elevation, fovy_deg=45.0, aspect=w / h)
    for p in pts:
        col, row = view.project(p, 45.0, w, h)
        assert -1e-6 <= col <= w + 1e-6 and -1e-6 <= row <= h + 1e-6


def test_observer_is_deterministic_and_faces_the_robot(robots):
    robot = robots("tabletop")
    with Renderer(robot, RenderSettings.preset("video", W, H)) as r:
        assert r.observer == observer_view(robot, W / H)
    view = observer_view(robot, W / H)
    assert view.azimuth == pytest.approx(180.0)  # tabletop faces +x: camera looks along -x
    assert view.elevation < 0


def test_subtree_geoms():
    model = mujoco.MjModel.from_xml_string("""<mujoco><worldbody>
      <body name="a"><geom name="ga" size="0.1"/><body name="b"><geom name="gb" size="0.1"/>
        <body name="c"><geom name="gc" size="0.1"/></body></body></body>
      <body name="d"><geom name="gd" size="0.1"/></body></worldbody></mujoco>""")
    names = lambda gs: {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in gs}  # noqa: E731
    assert names(subtree_geoms(model, ["b"])) == {"gb", "gc"}
    assert names(subtree_geoms(model, ["a", "d"])) == {"ga", "gb", "gc", "gd"}


# --- real robots: a couple of joints each, rendered directly --------------------------------

CASES = [
    ("unitree_g1", "left_elbow_joint"),
    ("google_robot", "joint_wrist"),
    ("google_robot", "joint_finger_left"),  # default sits on the lower limit: the minus pose is it
    ("hello_robot_stretch_3", "joint_arm_l3"),  # moves its followers l0..l2 too
    ("pal_tiago", "arm_1_joint"),
    ("pal_tiago", "torso_lift_joint"),
    (str(DUCK), "head_pitch"),
]


@pytest.fixture(scope="module")
def renderers(robots):
    cache: dict[str, Renderer] = {}

    def get(source: str) -> Renderer:
        if source not in cache:
            cache[source] = Renderer(robots(source), RenderSettings.preset("critic", W, H))
        return cache[source]

    yield get
    for r in cache.values():
        r.close()


@pytest.mark.menagerie
@pytest.mark.parametrize("source,joint_name", CASES, ids=[f"{s.split('/')[-1]}-{j}" for s, j in CASES])
def test_joint_poses_render_and_the_zoom_frames_the_moved_body(robots, renderers, source, joint_name):
    robot = robots(source)
    r = renderers(source)
    model = robot.model
    joint = robot.profile.joint(joint_name)
    values = joint.samples(0.5)
    poses = [{joint_name: v} for v in values]
    zoom = zoom_view(robot, [joint.body], poses, r.settings.aspect, r.observer)
    assert zoom.distance < r.observer.distance
    assert (zoom.azimuth, zoom.elevation) == (r.observer.azimuth, r.observer.elevation)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, joint.body)
    fovy = float(model.vis.global_.fovy)
    full, close = [], []
    for pose in poses:
        close.append(r.render(robot.qpos(pose), zoom))
        full.append(r.render(robot.qpos(pose), r.observer))
        for view in (zoom, r.observer):  # the moved body is in both frames
            col, row = view.project(r.data.xpos[body], fovy, W, H)
            assert 0 <= col <= W and 0 <= row <= H, (view, col, row)
    for im in full + close:
        assert im.std() > 10
    for i in (0, 2):
        if values[i] == values[1]:  # clipped onto the default: the same picture
            assert mean_diff(close[i], close[1]) == 0.0
        else:
            assert mean_diff(close[i], close[1]) > 0.5, values
            assert mean_diff(full[i], full[1]) > 0.0
    assert values[0] != values[2]


@pytest.mark.menagerie
def test_every_full_view_of_a_robot_uses_its_one_observer(robots, renderers):
    robot = robots("pal_tiago")
    r = renderers("pal_tiago")
    assert r.observer == observer_view(robot, W / H)
    # the observer is fitted to the reach: every arm joint at its sampled extremes stays in frame
    model = robot.model
    fovy = float(model.vis.global_.fovy)
    data = mujoco.MjData(model)
    for joint in robot.profile.joints:
        if joint.group != "arm":
            continue
        for value in joint.samples(0.5):
            data.qpos[:] = robot.qpos({joint.name: value})
            mujoco.mj_kinematics(model, data)
            for b in range(1, model.nbody):
                col, row = r.observer.project(data.xpos[b], fovy, W, H)
                assert -1 <= col <= W + 1 and -1 <= row <= H + 1


def test_rendering_works_without_mujoco_gl_set(tmp_path):
    # a user's shell on a headless machine: crisp must choose EGL before mujoco is imported
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    code = ("from crisp import Robot, Renderer, RenderSettings\n"
            "r = Robot.load('tabletop')\n"
            "with Renderer(r, RenderSettings.preset('video', 64, 48)) as R:\n"
            "    print(R.render(r.qpos(), R.observer).std() > 5)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         cwd=tmp_path, timeout=120)
    assert out.returncode == 0, out.stderr[-1500:]
    assert out.stdout.strip() == "True"


def test_fit_view_keeps_points_on_the_view_axis_in_front_of_the_camera():
    # two points one behind the other along the viewing direction (found by hypothesis)
    pts = np.array([(0.0, 1.0, 0.0), (1.0, 1.0, 0.0)])
    view = fit_view(pts, azimuth=0.0, elevation=0.0, fovy_deg=45.0, aspect=4 / 3)
    for p in pts:
        depth = float((p - view.position()) @ (np.asarray(view.lookat) - view.position()))
        assert depth > 0
        col, row = view.project(p, 45.0, 400, 300)
        assert 0 <= col <= 400 and 0 <= row <= 300
