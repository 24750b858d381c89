"""A scenario's collision avoidance: the scene, the margin, and the clearance a run kept.

The predictive controller turns it into :class:`~predik.cycle.distance.DistanceRows`; the
peers (pink's barriers, mink's collision limit) read the same obstacles and margin; every run
of the scenario, with or without rows, is measured by :meth:`CollisionAvoidance.clearance`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from ..exceptions import InvalidInputError
from ..validation import FloatArray
from .scene import CollisionScene


@dataclass(frozen=True)
class CollisionAvoidance:
    """Keep the robot ``margin`` away from the scene's obstacles (and from itself).

    Attributes:
        scene: The robot's bodies, the obstacles, the checked pairs.
        margin: d_margin [m], the smallest distance allowed between any checked pair.
        pairs_per_instant: Distance rows per control instant (the nearest pairs get them).
        instants: Instants τ [s] besides the control instants whose predicted
            configurations get distance rows too, between the control instants (hard) and
            after the control horizon (soft, as the far bound rows); empty: the control
            instants only.
    """

    scene: CollisionScene
    margin: float = 0.02
    pairs_per_instant: int = 4
    instants: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.scene, CollisionScene):
            raise InvalidInputError(
                f"scene must be a CollisionScene, got {type(self.scene).__name__}"
            )
        margin = float(self.margin)
        if not (np.isfinite(margin) and margin >= 0.0):
            raise InvalidInputError(
                f"the collision margin must be a non-negative distance [m], got {self.margin!r}"
            )
        if not self.scene.obstacles and not self.scene.pairs:
            raise InvalidInputError(
                "collision avoidance needs obstacles or self-collision pairs; the scene has none"
            )

    def clearance(self, positions: FloatArray, times: FloatArray) -> Clearance:
        """The smallest distance between any checked pair over the samples, and where.

        Args:
            positions: q per sample, ``(m, n)``.
            times: The time of each sample [s], ``(m,)`` (where moving obstacles are).

        Every sample and every pair is checked. The broad phase skips pairs whose bounding
        spheres are more than the scene's reach apart, which cannot be the closest once a
        computed pair is within reach; if none is, every pair is computed.
        """
        found = self.scene.distances(positions, times, gradients=False).distance  # (m, P)
        if not found.size:
            raise InvalidInputError("clearance needs at least one sample and one pair")
        if not (np.min(found) <= self.scene.reach):  # all beyond reach (or NaN): compute all
            exact = replace(self.scene, reach=np.inf)
            found = exact.distances(positions, times, gradients=False).distance
        sample, pair = np.unravel_index(int(np.argmin(found)), found.shape)
        label = self.scene.pairs[int(pair)].label(self.scene.bodies, self.scene.obstacles)
        return Clearance(float(found[sample, pair]), label, float(np.asarray(times)[sample]))


class Clearance(NamedTuple):
    """The closest approach of a run.

    Attributes:
        distance: The smallest distance between any checked pair [m] (negative: overlap).
        pair: The pair, e.g. ``"link 2 – sphere 1"`` ("" if no pair came within reach).
        time: When [s] (NaN if no pair came within reach).
    """

    distance: float
    pair: str
    time: float
