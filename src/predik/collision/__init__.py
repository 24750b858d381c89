"""Obstacles and collision bodies, their signed distances and gradients (coal).

The rows that keep the predicted configurations clear of obstacles are
:class:`~predik.cycle.distance.DistanceRows`.
"""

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
    "Waypoints",
]
