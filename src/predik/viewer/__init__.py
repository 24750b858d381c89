"""See a run: one self-contained HTML page that replays it in 3-D (the ``[viewer]`` extra).

Built on MeshCat's viewer (three.js), inlined into the page with the robot's meshes, so the
page needs no network and no other file. :func:`build_page` makes the page of one or several
runs; ``predik run --html``, ``predik compare --out`` and ``predik view`` write it
(docs/viewer.md).
"""

from .page import DEFAULT_FRAME_RATE, Obstacle, RunView, build_page, save_page, scenario_obstacles

__all__ = [
    "DEFAULT_FRAME_RATE",
    "Obstacle",
    "RunView",
    "build_page",
    "save_page",
    "scenario_obstacles",
]
