"""Where the Fetch robot's MJCF lives: inside the installed gymnasium-robotics package.

recospec never copies the robot's XML or meshes; scenes are composed on top of the package's
own ``pick_and_place.xml`` (which includes ``shared.xml`` and ``robot.xml``), so a user's
installed gymnasium-robotics is the one source of the robot model.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from recospec.errors import UsageError

SCENE_FILE = "pick_and_place.xml"


def fetch_assets_dir() -> Path:
    """The directory ``gymnasium_robotics/envs/assets/fetch`` of the installed package.

    Found from the package's spec without importing it (importing gymnasium_robotics registers
    every robotics env and prints warnings; locating a file needs none of that).
    """
    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or not spec.submodule_search_locations:
        raise UsageError(
            "expected the gymnasium-robotics package (the Fetch robot's assets), found it not "
            "installed; install recospec's simulation extra: pip install 'recospec[sim]'"
        )
    for location in spec.submodule_search_locations:
        directory = Path(location) / "envs" / "assets" / "fetch"
        if (directory / SCENE_FILE).is_file():
            return directory
    raise UsageError(
        f"expected {SCENE_FILE} under gymnasium_robotics/envs/assets/fetch, found no such file "
        f"in {list(spec.submodule_search_locations)}"
    )


def fetch_scene_file() -> Path:
    """The Fetch pick-and-place scene every recospec task scene starts from."""
    return fetch_assets_dir() / SCENE_FILE
