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
        margin: d_margin [m], the smallest distance allowed between any checked pair; below
            the scene's reach (pairs beyond it get no rows).
        pairs_per_instant: Distance rows per control instant (the nearest pairs get them),
            an integer ≥ 1.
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
        if isinstance(self.margin, bool | str) or np.ndim(self.margin) != 0:
            raise InvalidInputError(
                f"the collision margin must be a non-negative distance [m], got {self.margin!r}"
            )
        margin = float(self.margin)
        if not (np.isfinite(margin) and margin >= 0.0):
            raise InvalidInputError(
                f"the collision margin must be a non-negative distance [m], got {self.margin!r}"
            )
        if not margin < float(self.scene.reach):
            raise InvalidInputError(
                f"the collision margin {margin!r} m must be smaller than the scene's reach "
                f"{self.scene.reach!r} m (pairs farther apart than the reach get no distance "
                "rows, so a margin beyond it is never enforced); raise the reach"
            )
        ppi = self.pairs_per_instant
        if isinstance(ppi, bool) or not isinstance(ppi, (int, np.integer)) or ppi < 1:
            raise InvalidInputError(
                f"pairs_per_instant must be an integer of at least 1, got {ppi!r}"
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
        computed pair is within reach; if none is, every pair is computed. A sample that is
        not finite (a diverged run) makes the clearance NaN: unknown, not clear.
        """
        positions = np.asarray(positions, dtype=float)
        times = np.asarray(times, dtype=float)
        if positions.ndim != 2 or times.shape != (len(positions),):
            raise InvalidInputError(
                f"clearance needs q per sample (m, n) and one time per sample (m,), got "
                f"shapes {positions.shape} and {times.shape}"
            )
        if not (np.isfinite(positions).all() and np.isfinite(times).all()):
            # A diverged run: a NaN configuration has no distance (the scene would read it
            # as beyond reach, inf); its clearance is unknown, not large.
            return Clearance(float("nan"), "", float("nan"))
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
        distance: The smallest distance between any checked pair [m] (negative: overlap;
            NaN when a sample's configuration or time is not finite).
        pair: The pair, e.g. ``"link 2 – sphere 1"`` ("" when the distance is NaN).
        time: When [s] (NaN when the distance is NaN).
    """

    distance: float
    pair: str
    time: float
