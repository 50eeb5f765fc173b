"""The render pool: spawned workers, same images as one process, flat scripts allowed."""

import subprocess
import sys
import textwrap

import numpy as np

from crisp.backends.parallel import RenderPool
from crisp.backends.render import RenderSettings


def test_pool_renders_the_same_images_in_order_as_one_process(robots):
    robot = robots("tabletop")
    settings = RenderSettings.preset("video", 96, 72)
    from crisp.backends.render import observer_view

    view = observer_view(robot, settings.aspect)
    jobs = [(robot.qpos({"head_pan": -1.0 + 0.25 * i}), view) for i in range(9)]
    with RenderPool(robot, settings, workers=1) as one, RenderPool(robot, settings, workers=2,
                                                                    chunk=2) as two:
        a, b = one.render(jobs), two.render(jobs)
    assert len(a) == len(b) == 9
    assert all(np.abs(x.astype(int) - y).max() <= 2 for x, y in zip(a, b, strict=True))
    assert np.abs(a[0].astype(int) - a[-1]).mean() > 0.5  # the head really turned


def test_a_flat_script_without_a_main_guard_renders_with_workers(tmp_path):
    # spawned workers must not re-run the user's script (it would spawn workers again)
    script = tmp_path / "flat.py"
    script.write_text(textwrap.dedent("""
        from crisp.backends.parallel import RenderPool
        from crisp.backends.render import RenderSettings, observer_view
        from crisp.robot import Robot
        robot = Robot.load("tabletop")
        settings = RenderSettings.preset("video", 64, 48)
        view = observer_view(robot, settings.aspect)
        with RenderPool(robot, settings, workers=2, chunk=1) as pool:
            images = pool.render([(robot.qpos(), view)] * 4)
        print("rendered", len(images))
    """))
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=180, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.count("rendered 4") == 1


def test_workers_can_start_before_the_robot_is_loaded(robots):
    import pytest

    from crisp.backends.render import observer_view
    from crisp.errors import RenderError

    settings = RenderSettings.preset("video", 64, 48)
    with RenderPool(None, settings, workers=2, chunk=1) as pool:
        pool.start()
        with pytest.raises(RenderError, match="attach"):
            pool.render([])
        robot = robots("tabletop")
        pool.attach(robot)
        view = observer_view(robot, settings.aspect)
        images = pool.render([(robot.qpos(), view)] * 4)
    assert len(images) == 4 and images[0].shape == (48, 64, 3) and images[0].std() > 5
