"""Test setup: the offline menagerie and headless rendering, set only when unset."""

import os
from pathlib import Path

import pytest

_SHARED = Path(__file__).resolve().parents[2] / "shared" / "menagerie"
if "MENAGERIE_ROOT" not in os.environ and _SHARED.is_dir():
    os.environ["MENAGERIE_ROOT"] = str(_SHARED)
os.environ.setdefault("MUJOCO_GL", "egl")
if "CRISP_CACHE_DIR" not in os.environ:  # tests never write outside temporary folders
    import tempfile

    os.environ["CRISP_CACHE_DIR"] = tempfile.mkdtemp(prefix="crisp-test-cache-")

MENAGERIE = Path(os.environ.get("MENAGERIE_ROOT", "/nonexistent"))
DUCK = MENAGERIE / "open_duck_mini_v2"
PAPER_ROBOTS = ["unitree_g1", "google_robot", "hello_robot_stretch_3", "pal_tiago", str(DUCK)]


def pytest_collection_modifyitems(config, items):
    if MENAGERIE.is_dir():
        return
    skip = pytest.mark.skip(reason="MENAGERIE_ROOT robots not available")
    for item in items:
        if "menagerie" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def robots():
    """Robots loaded once per session, by source."""
    from crisp.robot import Robot

    cache: dict[str, Robot] = {}

    def get(source: str) -> Robot:
        if source not in cache:
            cache[source] = Robot.load(source)
        return cache[source]

    return get
