r"""A URDF robot's collision bodies: the URDF's collision geometry, read by Pinocchio.

``shapes="meshes"`` (the default): meshes become their convex hulls (coal's GJK/EPA then gives
a signed distance, negative when two bodies overlap; a mesh's triangle soup gives none),
primitives stay as they are; every scene pair goes through coal.

``shapes="capsules"``: each link's collision geometry (all its objects merged) is bounded by
one capsule, which the scene's closed-form fast path (:mod:`predik.collision.primitives`)
computes in a few NumPy passes. The capsule contains every part of the geometry, so its
distances never exceed the mesh's (conservative): every object is a set of balls in the
joint's frame (a convex hull's or a box's vertices: radius 0; a sphere: itself; a capsule or a
cylinder: the two balls at its axis ends, whose hull contains it), the axis u is their centres'
principal direction (SVD), shifted in the perpendicular plane to the middle of the balls'
extent there; the radius r is the largest radial reach ρᵢ + rᵢ; the segment [a, b] along u is
the shortest that keeps each ball inside, a ball at axial coordinate tᵢ being inside iff
:math:`a - s_i \le t_i \le b + s_i`, :math:`s_i = \sqrt{(r - r_i)^2 - \rho_i^2}`: a =
minᵢ(tᵢ + sᵢ), b = maxᵢ(tᵢ − sᵢ) (a sphere where a > b). A lone sphere or capsule is
bounded exactly. The bodies are then named after their links (for the Panda: link0…link7,
hand and the two fingers, whose four boxes each become one capsule).

The self-collision pairs are every pair of bodies on different links minus the pairs the
robot's SRDF disables (for the Panda, example-robot-data's ``panda.srdf``: adjacent links and
pairs that never collide) and minus the pairs on adjacent links, which touch at their joint;
the same pairs of links with either shape.

Placements and point Jacobians come from one ``computeJointJacobians`` per configuration:
Pinocchio's world-frame ``data.J`` holds each joint's twist at the world origin, so the point
Jacobian of p on a body is :math:`J_p = M_j \odot (J_v - [p]_\times J_\omega)` with M_j the
columns of the body's supporting joints (robots with mimic joints take each joint's
``getJointJacobian`` instead, which applies Pinocchio's chain rule).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from ..exceptions import InvalidInputError, RobotModelError
from ..robots.chain import JointChain
from ..robots.pinocchio import PinocchioRobot, _is_mimic
from ..tasks.orientation import skew
from ..validation import FloatArray
from .bodies import IntArray
from .primitives import place, segments_of
from .shapes import rotation_onto_z


class UrdfBodies:
    """The collision bodies of a :class:`~predik.robots.pinocchio.PinocchioRobot`.

    Args:
        robot: The robot (its URDF and its reduced model: locked joints are fixed here too).
        srdf: An SRDF whose ``disable_collisions`` pairs are not checked; default the
            ``srdf/*.srdf`` next to the URDF's folder if there is exactly one.
        shapes: ``"meshes"``: the geometry itself (convex hulls); ``"capsules"``: one bounding
            capsule per link (see the module), for the fast path.
        compiled: Compute the joints' placements by the compiled
            :class:`~predik.robots.chain.JointChain` where numba is installed; False: its NumPy
            code, the reference.
    """

    def __init__(
        self,
        robot: PinocchioRobot,
        srdf: str | Path | None = None,
        shapes: Literal["meshes", "capsules"] = "meshes",
        compiled: bool = True,
    ) -> None:
        import pinocchio as pin

        if shapes not in ("meshes", "capsules"):
            raise InvalidInputError(f"shapes must be 'meshes' or 'capsules', got {shapes!r}")
        self.robot, self.n_joints, self.shapes = robot, robot.n_joints, shapes
        urdf = Path(robot.urdf).resolve()
        folders = [str(folder) for folder in urdf.parents]  # where package:// paths resolve
        try:
            geometry = pin.buildGeomFromUrdf(
                robot.model, str(urdf), pin.GeometryType.COLLISION, package_dirs=folders
            )
        except ValueError as error:
            raise RobotModelError(
                f"the collision geometry of {urdf} does not load: {error}"
            ) from error
        if geometry.ngeoms == 0:
            raise RobotModelError(f"{urdf} has no collision geometry to keep clear of obstacles")
        self._pin, self._model, self._data = pin, robot.model, robot.model.createData()
        self._geometry, self._geometry_data = geometry, geometry.createData()
        objects = list(geometry.geometryObjects)
        links = [str(self._model.frames[int(item.parentFrame)].name) for item in objects]
        joints = [int(item.parentJoint) for item in objects]
        if shapes == "meshes":
            self.names = tuple(str(item.name) for item in objects)
            self._shapes = [_convex(item.geometry) for item in objects]
            self._local = np.array([item.placement.homogeneous for item in objects])
            self._links = links
        else:
            self._links = list(dict.fromkeys(links))  # in the URDF's order
            self.names = tuple(self._links)
            self._shapes, local = [], []
            for link in self._links:
                members = [item for item, name in zip(objects, links, strict=True) if name == link]
                shape, placement = _bounding_capsule(link, members)
                self._shapes.append(shape)
                local.append(placement)
            self._local = np.array(local)
            joints = [joints[links.index(link)] for link in self._links]
        self._joint = np.array(joints, dtype=int)
        self.srdf = _default_srdf(urdf) if srdf is None else Path(srdf)
        self.self_pairs = self._self_pairs()
        self._jacobians_at = b""  # the q whose joint Jacobians self._data holds
        # The joints that place bodies, and the columns of each body's supporting joints.
        self._placing = np.unique(self._joint)
        self._slot = np.searchsorted(self._placing, self._joint)
        self._placing_joints = [int(j) for j in self._placing]
        self._mimic = any(_is_mimic(self._model, j) for j in range(1, self._model.njoints))
        self._chain = None if self._mimic else JointChain(self._model, compiled=compiled)
        # Meshes that are all capsules and spheres have axes too (the scene's fast path).
        self._segments = segments_of(self._shapes) if shapes == "meshes" else None
        mask = np.zeros((len(self.names), self.n_joints), dtype=bool)
        for b, joint in enumerate(self._joint):
            for support in self._model.supports[int(joint)]:
                if support > 0:
                    start = int(self._model.joints[int(support)].idx_v)
                    mask[b, start : start + int(self._model.joints[int(support)].nv)] = True
        self._mask: npt.NDArray[np.bool_] = mask
        self._frames_at: tuple[tuple[int, ...], bytes] = ((), b"")
        self._frames_cache: FloatArray = np.zeros(0)
        self._kinematics_at: tuple[tuple[int, ...], bytes] = ((), b"")
        self._kinematics_cache: tuple[FloatArray, FloatArray, FloatArray] = (
            np.zeros(0),
            np.zeros(0),
            np.zeros(0),
        )
        if shapes == "capsules":
            ends = np.zeros((len(self.names), 2, 4))
            for b, shape in enumerate(self._shapes):
                half = float(getattr(shape, "halfLength", 0.0))
                ends[b, :, 2], ends[b, :, 3] = (-half, half), 1.0
            # The axis ends in the joint frames, homogeneous columns: (B, 4, 2).
            self._ends = self._local @ ends.transpose(0, 2, 1)
            self._local_ends = np.ascontiguousarray(self._ends[:, :3].transpose(0, 2, 1))

    @property
    def fixed_bodies(self) -> tuple[int, ...]:
        """The bodies fixed to the world (on joint 0: the Panda's ``panda_link0``)."""
        return tuple(int(b) for b in np.flatnonzero(self._joint == 0))

    def __repr__(self) -> str:
        return f"UrdfBodies({self.robot.name!r}, {len(self.names)} bodies, shapes={self.shapes!r})"

    def geometries(self) -> list[Any]:
        """The bodies' coal shapes (meshes as convex hulls, or the bounding capsules)."""
        return list(self._shapes)

    def _kinematics(self, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The placing joints' frames ``(m, J, 4, 4)``, world Jacobians ``(m, 6, n)``, rows.

        The rows ``(m, 12, n)`` are J_v, then ε J_ω (row jk: Σ_i ε_ijk J_ωi, for
        :meth:`normal_jacobians`). One ``computeJointJacobians`` per configuration (it runs
        the forward kinematics too), or from :data:`BATCHED_FROM` configurations on, the same
        numbers by :class:`~predik.robots.chain.JointChain` for all of them at once (reading
        Pinocchio's results costs more per configuration than its call); the last
        configurations' result is kept for the next call at the same q.
        """
        configurations = np.atleast_2d(np.asarray(q, dtype=float))
        key = (configurations.shape, configurations.tobytes())
        if key == self._kinematics_at:
            return self._kinematics_cache
        if self._chain is not None and configurations.shape[0] >= BATCHED_FROM:
            every = self._joint_frames(configurations)
            frames, twists = every[:, self._placing], self._chain.world_jacobians(every)
        else:
            frames, twists = self._pinocchio_kinematics(configurations)
        rows = np.concatenate((twists[:, :3], _LEVI_CIVITA_ROWS @ twists[:, 3:]), axis=1)
        self._kinematics_at, self._kinematics_cache = key, (frames, twists, rows)
        return frames, twists, rows

    def _joint_frames(self, configurations: FloatArray) -> FloatArray:
        """Every joint's world placement ``(m, J, 4, 4)`` by the joint chain.

        The last configurations' result is kept for the next call at the same q.
        """
        assert self._chain is not None
        key = (configurations.shape, configurations.tobytes())
        if key != self._frames_at:
            self._frames_at, self._frames_cache = key, self._chain.frames(configurations)
        return self._frames_cache

    def joint_support(self) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]] | None:
        """Whether joint l moves body b ``(B, n)`` and which joints turn ``(n,)``.

        None with mimic joints (one joint's motion moves several coordinates) and for
        ``shapes="meshes"`` (:meth:`capsule_motions` is for capsules).
        """
        if self._chain is None or self.shapes != "capsules":
            return None
        return self._mask, self._chain.revolute

    def capsule_motions(
        self, q: FloatArray, compiled: bool = True
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """The capsules' axes ``(m, B, 3)`` twice, the joints' world axes and origins twice.

        The latter ``(m, n, 3)``; for ``shapes="capsules"`` and no mimic joints.

        ``compiled``: by :func:`predik.compiled.chain_motions` where numba is installed.
        """
        chain = self._chain
        if chain is None or self.shapes != "capsules":
            raise InvalidInputError(
                "capsule motions need shapes='capsules' and a robot without mimic joints"
            )
        configurations = np.atleast_2d(np.asarray(q, dtype=float))
        m, count = configurations.shape[0], len(self.names)
        if compiled and chain.compiled:
            start, end = np.empty((m, count, 3)), np.empty((m, count, 3))
            axes, origins = np.empty((m, self.n_joints, 3)), np.empty((m, self.n_joints, 3))
            chain.capsule_motions(
                configurations, self._joint, self._local_ends, start, end, axes, origins
            )
            return start, end, axes, origins
        first, last = self.axes(configurations)
        turns, about = chain.motions(self._joint_frames(configurations))
        contiguous = np.ascontiguousarray
        return contiguous(first), contiguous(last), turns, about

    def _pinocchio_kinematics(self, configurations: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The placing joints' frames and the world Jacobians by Pinocchio, one by one.

        With mimic joints the Jacobians are NaN: Pinocchio's ``data.J`` has a column per
        joint there, not per coordinate, and the bodies' Jacobians come from
        :meth:`_mimic_twists` (its chain rule) instead.
        """
        pin = self._pin
        pins = self.robot.to_configuration(configurations)
        frames = np.empty((len(pins), self._placing.size, 4, 4))
        twists = np.full((len(pins), 6, self.n_joints), np.nan)
        placing = self._placing_joints
        start = 1 if placing[0] == 0 else 0
        frames[:, :start] = np.eye(4)  # the world: joint 0
        model, data, update = self._model, self._data, pin.computeJointJacobians
        for i, configuration in enumerate(pins):
            update(model, data, configuration)
            placements = data.oMi.tolist()
            frames[i, start:] = [placements[joint].np for joint in placing[start:]]
            if not self._mimic:
                twists[i] = data.J
        self._jacobians_at = b""  # self._data now holds these configurations' last one
        return frames, twists

    def placements(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """World rotations ``(..., B, 3, 3)`` and positions ``(..., B, 3)`` of the bodies."""
        frames = self._kinematics(q)[0]
        placed = frames[:, self._slot] @ self._local  # (m, B, 4, 4)
        count = len(self.names)
        shape = np.shape(q)[:-1]
        return (
            placed[..., :3, :3].reshape(*shape, count, 3, 3),
            placed[..., :3, 3].reshape(*shape, count, 3),
        )

    def axes(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The capsules' axis ends in the world, ``(m, B, 3)`` twice.

        With ``shapes="meshes"`` for geometry that is all capsules and spheres (a sphere's axis
        is its centre, twice).
        """
        configurations = np.atleast_2d(np.asarray(q, dtype=float))
        if self.shapes != "capsules":
            if self._segments is None:
                raise InvalidInputError(
                    "axes need capsules: shapes='capsules', or collision geometry that is all "
                    "capsules and spheres"
                )
            rotations, positions = self.placements(configurations)
            return (
                place(rotations, positions, self._segments.start),
                place(rotations, positions, self._segments.end),
            )
        if self._chain is not None:  # the placing joints' frames only, without Jacobians
            frames = self._joint_frames(configurations)[:, self._placing]
        else:
            frames = self._kinematics(configurations)[0]
        ends = frames[:, self._slot, :3] @ self._ends  # (m, B, 3, 2)
        return ends[..., 0], ends[..., 1]

    def point_jacobian(self, q: FloatArray, body: int, point: FloatArray) -> FloatArray:
        """∂p/∂q of a point on ``body``: the parent joint's ``J_v − [p − o]× J_ω`` (world axes).

        The joint Jacobians of a configuration are computed once and kept for the next call
        at the same q (a scene asks for several bodies at each configuration).
        """
        pin = self._pin
        joint = int(self._joint[body])
        if joint == 0:  # fixed to the world
            return np.zeros((3, self.n_joints))
        configuration = np.asarray(q, dtype=float)
        key = configuration.tobytes()
        if key != self._jacobians_at:
            pin.computeJointJacobians(
                self._model, self._data, self.robot.to_configuration(configuration)
            )
            self._jacobians_at = key
        jacobian = pin.getJointJacobian(
            self._model, self._data, joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        ).reshape(6, self.n_joints)
        lever = np.asarray(point, dtype=float) - self._data.oMi[joint].translation
        return jacobian[:3] - skew(lever) @ jacobian[3:]

    def point_jacobians(self, q: FloatArray, bodies: IntArray, points: FloatArray) -> FloatArray:
        """Batched :meth:`point_jacobian`, ``(m, P, 3, n)``: ``M_j ⊙ (J_v + J_ω × p)``.

        Args:
            q: Configurations ``(m, n)``.
            bodies: Body indices ``(m, P)`` or ``(P,)``.
            points: World points [m] ``(m, P, 3)``.
        """
        configurations = np.atleast_2d(np.asarray(q, dtype=float))
        points = np.asarray(points, dtype=float)
        index = np.broadcast_to(np.asarray(bodies), points.shape[:-1])
        if self._mimic:
            twist = self._mimic_twists(configurations)[np.arange(len(points))[:, None], index]
        else:
            _, world, _ = self._kinematics(configurations)  # (m, 6, n)
            twist = world[:, None] * self._mask[index][:, :, None, :]  # (m, P, 6, n)
        linear, angular = twist[:, :, :3], twist[:, :, 3:]
        p = points[..., :, None]  # (m, P, 3, 1)
        return linear + np.stack(  # ω × p, column by column
            (
                angular[:, :, 1] * p[:, :, 2] - angular[:, :, 2] * p[:, :, 1],
                angular[:, :, 2] * p[:, :, 0] - angular[:, :, 0] * p[:, :, 2],
                angular[:, :, 0] * p[:, :, 1] - angular[:, :, 1] * p[:, :, 0],
            ),
            axis=2,
        )

    def normal_jacobians(
        self, q: FloatArray, bodies: IntArray, points: FloatArray, normals: FloatArray
    ) -> FloatArray:
        """``nᵀ J_p`` ``(m, P, n)``: the wrench (n, p × n) on the masked world twists."""
        configurations = np.atleast_2d(np.asarray(q, dtype=float))
        normals = np.asarray(normals, dtype=float)
        index = np.asarray(bodies)
        if self._mimic:
            moment = np.cross(points, normals)  # p × n
            wrench = np.concatenate((normals, moment), axis=-1)  # (m, P, 6)
            twist = self._mimic_twists(configurations)
            rows = np.arange(len(configurations))[:, None]
            return np.einsum("mpk,mpkn->mpn", wrench, twist[rows, index])
        # (p × n)·ω = Σ_jk p_j n_k (Σ_i ε_ijk ω_i): the outer product p nᵀ on the rows ε ω.
        outer = (np.asarray(points)[..., :, None] * normals[..., None, :]).reshape(
            *normals.shape[:-1], 9
        )
        _, _, twist_rows = self._kinematics(configurations)  # (m, 12, n): J_v, then ε J_ω
        wrench = np.concatenate((normals, outer), axis=-1)  # (m, P, 12)
        return (wrench @ twist_rows) * self._mask[index]

    def _mimic_twists(self, configurations: FloatArray) -> FloatArray:
        """Each body's world-frame joint Jacobian ``(m, B, 6, n)`` (Pinocchio's chain rule)."""
        pin = self._pin
        twists = np.zeros((len(configurations), len(self.names), 6, self.n_joints))
        for i, configuration in enumerate(self.robot.to_configuration(configurations)):
            pin.computeJointJacobians(self._model, self._data, configuration)
            for b, joint in enumerate(self._joint):
                if joint:
                    twists[i, b] = pin.getJointJacobian(
                        self._model, self._data, int(joint), pin.ReferenceFrame.WORLD
                    )
        self._jacobians_at = b""  # self._data holds the last configuration's
        return twists

    def lever_bounds(self) -> FloatArray | None:
        """|∂p/∂q_l| per body and joint ``(B, n)``, for every point: None unless all joints turn.

        The distance from joint l's origin to a point of a body it moves is at most the sum of
        the joint offsets along the chain between them plus the point's distance from its own
        joint (triangle inequality, whatever the configuration), so a turn of joint l by δ
        moves the point by at most that times δ. Prismatic joints lengthen the chain and mimic
        joints move several at once: no bound is given then (None).
        """
        model = self._model
        kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
        if self._mimic or any("P" in kind.removeprefix("JointModel") for kind in kinds):
            return None
        offsets = [float(np.linalg.norm(p.translation)) for p in model.jointPlacements]
        reach = []  # each body's farthest point from its joint's origin
        for b, shape in enumerate(self._shapes):
            shape.computeLocalAABB()
            centre = self._local[b, :3, :3] @ np.asarray(shape.aabb_center) + self._local[b, :3, 3]
            reach.append(float(np.linalg.norm(centre)) + float(shape.aabb_radius))
        levers = np.zeros((len(self.names), self.n_joints))
        for joint in range(1, model.njoints):
            column = int(model.joints[joint].idx_v)
            for b, parent in enumerate(self._joint):
                chain = list(model.supports[int(parent)])
                if joint not in chain:
                    continue
                between = chain[chain.index(joint) + 1 :]
                levers[b, column] = sum(offsets[j] for j in between) + reach[b]
        return levers

    def _self_pairs(self) -> tuple[tuple[int, int], ...]:
        """Bodies on different, non-adjacent links, minus the SRDF's disabled pairs."""
        parents = self._model.parents
        disabled = _disabled_links(self.srdf) if self.srdf is not None else set()
        link = self._links
        pairs = []
        for i in range(len(self.names)):
            for j in range(i + 1, len(self.names)):
                a, b = int(self._joint[i]), int(self._joint[j])
                adjacent = a == b or parents[a] == b or parents[b] == a
                if adjacent or frozenset((link[i], link[j])) in disabled:
                    continue
                pairs.append((i, j))
        return tuple(pairs)


def _convex(shape: Any) -> Any:
    """A mesh's convex hull (coal), a primitive as it is."""
    if hasattr(shape, "buildConvexRepresentation"):
        shape.buildConvexRepresentation(False)
        return shape.convex
    return shape


def _balls(link: str, item: Any) -> tuple[FloatArray, FloatArray]:
    """Balls (centres ``(K, 3)`` in the joint's frame, radii ``(K,)``) whose hull holds it."""
    import coal

    shape = _convex(item.geometry)
    if isinstance(shape, coal.Sphere):
        centres, radii = np.zeros((1, 3)), np.array([float(shape.radius)])
    elif isinstance(shape, (coal.Capsule, coal.Cylinder)):
        half = float(shape.halfLength)
        centres = np.array([[0.0, 0.0, -half], [0.0, 0.0, half]])
        radii = np.full(2, float(shape.radius))
    elif isinstance(shape, coal.Box):
        sides = np.asarray(shape.halfSide, dtype=float)
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        centres, radii = signs * sides, np.zeros(8)
    elif hasattr(shape, "points"):
        centres = np.asarray(shape.points(), dtype=float).reshape(-1, 3)
        radii = np.zeros(len(centres))
    else:
        raise RobotModelError(
            f"{link}'s collision object {item.name} ({type(shape).__name__}) has no bounding "
            "capsule here; use shapes='meshes'"
        )
    placement = item.placement
    return centres @ np.asarray(placement.rotation).T + placement.translation, radii


def _bounding_capsule(link: str, members: list[Any]) -> tuple[Any, FloatArray]:
    """The coal capsule (or sphere) around a link's objects and its frame in the joint's, 4×4.

    See the module: principal axis, radius the largest radial reach, the shortest segment.
    """
    import coal

    parts = [_balls(link, item) for item in members]
    centres = np.concatenate([c for c, _ in parts])
    radii = np.concatenate([r for _, r in parts])
    mean = centres.mean(axis=0)
    if len(centres) > 1 and np.ptp(centres, axis=0).max() > 0.0:
        basis = np.linalg.svd(centres - mean, full_matrices=True)[2]  # rows: u, v, w
    else:
        basis = np.eye(3)[[2, 0, 1]]
    basis[0] *= np.sign(basis[0][np.argmax(np.abs(basis[0]))])  # deterministic sign
    local = (centres - mean) @ basis.T  # (K, 3): t, and the two perpendicular coordinates
    low = (local[:, 1:] - radii[:, None]).min(axis=0)
    high = (local[:, 1:] + radii[:, None]).max(axis=0)
    offset = 0.5 * (low + high)  # the axis through the middle of the perpendicular extent
    rho = np.linalg.norm(local[:, 1:] - offset, axis=1)
    radius = float((rho + radii).max())
    reach = np.sqrt(np.maximum((radius - radii) ** 2 - rho**2, 0.0))
    t = local[:, 0]
    a, b = float((t + reach).min()), float((t - reach).max())
    if a > b:  # every ball fits in a sphere about any point of [b, a]
        a = b = 0.5 * (a + b)
    axis = basis[0]
    centre = mean + basis[1:].T @ offset + axis * 0.5 * (a + b)
    frame = np.eye(4)
    frame[:3, :3], frame[:3, 3] = rotation_onto_z(axis), centre
    length = b - a
    shape = coal.Capsule(radius, length) if length > 1e-9 else coal.Sphere(radius)
    return shape, frame


BATCHED_FROM = 4
"""From this many configurations on, :class:`UrdfBodies` computes their kinematics batched
(:class:`~predik.robots.chain.JointChain`) rather than by Pinocchio one by one: the two agree to
rounding (tests/test_chain.py), the batched one costs about the same for one configuration as
for ten (docs/performance.md#obstacles)."""

_LEVI_CIVITA = np.zeros((3, 3, 3))
_LEVI_CIVITA[0, 1, 2] = _LEVI_CIVITA[1, 2, 0] = _LEVI_CIVITA[2, 0, 1] = 1.0
_LEVI_CIVITA[0, 2, 1] = _LEVI_CIVITA[2, 1, 0] = _LEVI_CIVITA[1, 0, 2] = -1.0
_LEVI_CIVITA_ROWS = _LEVI_CIVITA.transpose(1, 2, 0).reshape(9, 3)  # row jk: ε_ijk over i


def _default_srdf(urdf: Path) -> Path | None:
    """The one ``*.srdf`` under the URDF's package folder, if exactly one."""
    found = sorted(urdf.parents[1].glob("srdf/*.srdf"))
    return found[0] if len(found) == 1 else None


def _disabled_links(srdf: Path) -> set[frozenset[str]]:
    """The ``<disable_collisions link1= link2=/>`` pairs of an SRDF."""
    import xml.etree.ElementTree as ElementTree

    try:
        root = ElementTree.parse(srdf).getroot()
    except (OSError, ElementTree.ParseError) as error:
        raise RobotModelError(f"the SRDF {srdf} does not read: {error}") from error
    return {
        frozenset((item.get("link1", ""), item.get("link2", "")))
        for item in root.iter("disable_collisions")
    }
