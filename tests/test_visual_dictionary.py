"""D_visual (paper §III-A, Fig. 3): one labelled image per joint, from real MuJoCo renders.

Full dictionaries are rendered for the built-in tabletop and the (small) Open Duck Mini;
the other paper robots are covered joint by joint in test_render.py.
"""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest
from conftest import DUCK

from crisp.backends.parallel import RenderPool
from crisp.backends.render import Renderer, RenderSettings, observer_view
from crisp.fileio import read_png
from crisp.visual_dictionary import SAMPLE_FRACTION, VisualDictionary, build_visual_dictionary

W, H = 240, 180
TITLE, BAND, GAP = 30, 26, 4  # composite layout: title band, per-column label band, gaps


def panels(image: np.ndarray) -> dict[str, np.ndarray]:
    """The six panels of a joint composite: full/zoom x minus/default/plus."""
    out = {}
    for i, tag in enumerate(("minus", "default", "plus")):
        x = i * (W + GAP)
        out[f"full {tag}"] = image[TITLE + BAND:TITLE + BAND + H, x:x + W]
        out[f"zoom {tag}"] = image[TITLE + BAND + H:TITLE + BAND + 2 * H, x:x + W]
    return out


def mean_diff(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a.astype(np.int16) - b.astype(np.int16)).mean())


def build(robot, out, workers=1, progress=None):
    return build_visual_dictionary(robot, out, settings=RenderSettings.preset("critic", W, H),
                                   workers=workers, progress=progress)


@pytest.fixture(scope="module")
def tabletop_dictionary(robots, tmp_path_factory):
    calls: list[tuple[int, int]] = []
    out = tmp_path_factory.mktemp("dv-tabletop")
    d = build(robots("tabletop"), out, progress=lambda done, total: calls.append((done, total)))
    return d, out, calls


@pytest.fixture(scope="module")
def duck_dictionary(robots, tmp_path_factory):
    out = tmp_path_factory.mktemp("dv-duck")
    return build(robots(str(DUCK)), out), out


def check_dictionary(robot, dictionary: VisualDictionary, out) -> None:
    profile = robot.profile
    assert [e.joint for e in dictionary.entries] == list(profile.joint_names)
    assert dictionary.robot == robot.name
    assert dictionary.observer == observer_view(robot, W / H)
    assert (out / "overview.png").is_file() and read_png(out / "overview.png").std() > 20
    files = sorted(p.name for p in (out / "joints").iterdir())
    assert files == sorted(f"{n}.png" for n in profile.joint_names)  # no temp files left over
    default_panel = None
    for entry in dictionary.entries:
        joint = profile.joint(entry.joint)
        assert entry.values == joint.samples(SAMPLE_FRACTION)
        assert entry.unit == joint.unit
        image = read_png(entry.image)
        assert image.shape == (TITLE + BAND + 2 * H, 3 * W + 2 * GAP, 3)
        assert image.std() > 20
        p = panels(image)
        for name, panel in p.items():
            assert panel.std() > 15, (entry.joint, name)  # a real render, not a blank band
        # one observer for every full view: the default panel is the same in every image
        if default_panel is None:
            default_panel = p["full default"]
        assert mean_diff(p["full default"], default_panel) < 0.05, entry.joint
        for tag, value in (("minus", entry.values[0]), ("plus", entry.values[2])):
            if value == entry.values[1]:
                assert mean_diff(p[f"zoom {tag}"], p["zoom default"]) < 0.05
                continue
            assert mean_diff(p[f"full {tag}"], p["full default"]) > 0.2, (entry.joint, tag)
            assert mean_diff(p[f"zoom {tag}"], p["zoom default"]) > 1.5, (entry.joint, tag)
        # the zoom frames the moved body in all three poses
        model = robot.model
        data = mujoco.MjData(model)
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, joint.body)
        for value in entry.values:
            data.qpos[:] = robot.qpos({joint.name: value})
            mujoco.mj_kinematics(model, data)
            col, row = entry.zoom.project(data.xpos[body], float(model.vis.global_.fovy), W, H)
            assert 0 <= col <= W and 0 <= row <= H, (entry.joint, value)


def test_tabletop_dictionary(robots, tabletop_dictionary):
    d, out, _ = tabletop_dictionary
    check_dictionary(robots("tabletop"), d, out)


@pytest.mark.menagerie
def test_duck_dictionary(robots, duck_dictionary):
    d, out = duck_dictionary
    check_dictionary(robots(str(DUCK)), d, out)


def test_panels_are_the_renderers_own_images(robots, tabletop_dictionary):
    """Crops of the composite equal direct renders at the same poses and cameras."""
    d, _, _ = tabletop_dictionary
    robot = robots("tabletop")
    with Renderer(robot, d.settings) as r:
        assert r.observer == d.observer
        for name in ("head_tilt", "left_wrist"):
            entry = d.entry(name)
            p = panels(read_png(entry.image))
            for tag, value in zip(("minus", "default", "plus"), entry.values, strict=True):
                q = robot.qpos({name: value})
                assert mean_diff(p[f"full {tag}"], r.render(q, d.observer)) < 0.5
                assert mean_diff(p[f"zoom {tag}"], r.render(q, entry.zoom)) < 0.5


def test_progress_reports_every_job(tabletop_dictionary, robots):
    _, _, calls = tabletop_dictionary
    total = 1 + 5 * len(robots("tabletop").profile.joints)  # shared default + 5 per joint
    assert calls[-1] == (total, total)
    assert [c[0] for c in calls] == sorted(c[0] for c in calls)
    assert all(t == total for _, t in calls)


def test_dictionary_json_round_trip(tabletop_dictionary):
    d, out, _ = tabletop_dictionary
    again = VisualDictionary.load(out / "visual_dictionary.json")
    assert again == d
    assert json.loads((out / "visual_dictionary.json").read_text())["robot"] == "tabletop"
    with pytest.raises(KeyError, match="known: torso_yaw"):
        d.entry("tail_wag")


def test_pool_of_two_workers_renders_the_same_images_in_order(robots, tabletop_dictionary, tmp_path):
    d1, _, _ = tabletop_dictionary
    d2 = build(robots("tabletop"), tmp_path, workers=2)
    assert d2.observer == d1.observer
    for e1, e2 in zip(d1.entries, d2.entries, strict=True):
        assert e1.joint == e2.joint and e1.zoom == e2.zoom
        assert mean_diff(read_png(e1.image), read_png(e2.image)) < 0.5, e1.joint


def test_render_pool_lifecycle(robots):
    robot = robots("tabletop")
    settings = RenderSettings.preset("video", 64, 48)
    with RenderPool(robot, settings, workers=1) as pool:
        with Renderer(robot, settings) as r:
            view = r.observer
        jobs = [(robot.qpos({"torso_yaw": v}), view) for v in (-1.0, 0.0, 1.0)]
        images = pool.render(jobs)
        assert len(images) == 3 and mean_diff(images[0], images[2]) > 1.0
    pool.close()  # idempotent
