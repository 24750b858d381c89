"""Obstacles and collision bodies, their signed distances and gradients (coal).

The rows that keep the predicted configurations clear of obstacles are
:class:`~predik.cycle.distance.DistanceRows`.
"""

from typing import Any

from .bodies import CollisionBodies, PlanarLinks
from .scene import CollisionScene, Distances, Pair
from .shapes import Box, Capsule, HalfSpace, Obstacle, Sphere, Waypoints

__all__ = [
    "Box",
    "Capsule",
    "CollisionBodies",
    "CollisionScene",
    "Distances",
    "HalfSpace",
    "Obstacle",
    "Pair",
    "PlanarLinks",
    "Sphere",
    "UrdfBodies",
    "Waypoints",
]


def __getattr__(name: str) -> Any:
    """``UrdfBodies`` on first use: it imports Pinocchio (the ``[robots]`` extra)."""
    if name == "UrdfBodies":
        from .urdf import UrdfBodies

        return UrdfBodies
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
