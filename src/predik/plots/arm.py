"""The arm drawn at a few instants along its task (the paper's Figure 1), planar or 3-D.

A planar arm is drawn in its plane. A 3-D robot is drawn as two orthographic views that share
their vertical axis, like an engineering drawing: the projection onto the plane of the task
path (:func:`path_plane`), where the path keeps its true shape, and a side view perpendicular
to it, where the arm's reach toward the path shows. In these views lengths and coordinates in
metres are read off flat axes at equal scales; a matplotlib 3-D view shows the posture too, but
each point's depth is lost in the screen and its ticks lie on slanted axes, so neither the path
nor the arm can be measured. One projection alone is not enough: an arm reaching toward a path
seen face-on collapses onto a line (the Panda of ``panda-circle`` does in the path plane).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import matplotlib
import numpy as np

from ..collision.shapes import Box, Capsule, HalfSpace, Obstacle, Sphere
from ..exceptions import InvalidInputError
from ..simulation.log import RunLog
from ..tasks.reference import CartesianReference
from ..tasks.task import Task
from ..validation import FloatArray
from .files import new_figure

_WORLD = np.eye(3)
_FLAT = 1e-2  # second singular value below this fraction of the first: a straight path
_SKEW = 0.1  # sine of the angle below which two directions count as parallel
_LEGEND = {"fontsize": 8, "frameon": False, "loc": "upper left", "bbox_to_anchor": (1.01, 1.0)}


def arm_figure(
    robot: Any,
    log: RunLog,
    task: Task,
    instants: int = 7,
    title: str = "",
    obstacles: Sequence[Obstacle] = (),
) -> tuple[Any, Any]:
    """Desired path, executed end-effector path and the arm at ``instants`` times.

    The first configuration (the initial one, as in the paper's Figure 1) is drawn in black,
    later ones in colours of the viridis map, each with its time in the legend; the arm is the
    polyline through its base, its joints and its end effector (``robot.joint_positions(q)``,
    when the robot has it). The instants are evenly spaced in time, the last one at the end of
    the run unless the desired path is closed (its end would hide its start).

    A planar robot (``position_dim == 2``) is drawn in its x-y plane. A 3-D robot is drawn in
    two orthographic views with equal scales in metres (see the module's docstring): on the
    left the projection onto the path's plane (:func:`path_plane`), seen from the side where
    the in-plane horizontal axis points right, on the right the side view whose horizontal
    axis is the plane's normal. Axes along a world axis are labelled by it (``"y [m]"``),
    others by their direction in world coordinates.

    Args:
        robot: The robot of the run.
        log: The run's log (its positions are drawn).
        task: The task: its ``reference`` (position task) or ``position`` (pose task) gives the
            desired path.
        instants: Number of configurations drawn (at least 1).
        title: Figure title.
        obstacles: Drawn in a planar view (translucent red, where they are at the start):
            spheres as discs, capsules as stadiums, boxes as rectangles, half-spaces as their
            boundary line; not in the 3-D views.

    Returns:
        ``(fig, ax)``: ``ax`` the planar view or, for a 3-D robot, the path-plane view (the
        side view is ``fig.axes[1]``).
    """
    if not isinstance(instants, int) or instants < 1:
        raise InvalidInputError(f"instants must be a positive integer, got {instants!r}")
    desired = _desired_path(task)
    position = getattr(robot, "position", None)
    executed = None if position is None else np.asarray(position(log.positions))
    closed = desired is not None and bool(np.allclose(desired[0], desired[-1], atol=1e-9))
    last = log.positions.shape[0] - 1
    spaced = np.linspace(0, last, instants, endpoint=instants == 1 or not closed)
    indices = np.unique(spaced.astype(int))
    points_of = getattr(robot, "joint_positions", None)
    frames = None if points_of is None else np.asarray(points_of(log.positions[indices]))
    times = log.time[indices]
    if getattr(robot, "position_dim", 0) == 2:
        fig = new_figure((8.6, 6.2))
        ax = fig.subplots()
        _draw_view(ax, np.eye(2), desired, executed, frames, times, np.zeros(2))
        # Shapes first (the view grows to hold them), then the planes' lines within that view.
        planes = [o for o in obstacles if isinstance(o, HalfSpace)]
        for obstacle in [o for o in obstacles if not isinstance(o, HalfSpace)]:
            _draw_planar_obstacle(ax, obstacle)
        for plane in planes:  # the view reaches each plane's point
            ax.update_datalim([(plane.point + plane.placement(0.0)[1])[:2]])
        ax.autoscale_view()
        for obstacle in planes:
            _draw_planar_obstacle(ax, obstacle)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend(**_LEGEND)
        if title:
            ax.set_title(title, fontsize=11)
        fig.tight_layout()
        return fig, ax
    return _spatial_figure(desired, executed, frames, times, title)


def path_plane(points: FloatArray, base: FloatArray | None = None) -> FloatArray:
    """An orthonormal basis ``(u, v, n)`` of the plane of a 3-D path, for drawing.

    The plane is the best fit of the points (its normal n is the last right singular vector of
    the centred points). A straight path (second singular value below 1 % of the first) has no
    best-fit plane: the plane containing it and the vertical is chosen, where a drawing shows
    the height of the arm's joints; for a vertical line, the plane containing it and the
    ``base``; failing both, the one containing it and the world x axis.

    In the plane, v is the world vertical z projected on it (the world y axis for a plane
    within 6° of the horizontal), u = v × n; u and n are signed so that their largest world
    component is positive, and the view (u right, v up) is then seen from ±n.

    Args:
        points: The path, shape ``(N, 3)`` [m].
        base: A point off the path used for a vertical line [m], shape ``(3,)``; default the
            world origin.

    Returns:
        The rows ``u, v, n``, shape ``(3, 3)``.
    """
    array = np.asarray(points, dtype=float).reshape(-1, 3)
    centre = array.mean(axis=0)
    _, singular, axes = np.linalg.svd(array - centre)
    if singular[0] > 0.0 and singular[1] >= _FLAT * singular[0]:
        normal = axes[2]
    else:
        along = axes[0] if singular[0] > 0.0 else _WORLD[2]
        to_base = (np.zeros(3) if base is None else np.asarray(base, dtype=float)) - centre
        normal = next(
            (
                np.cross(along, w) / np.linalg.norm(np.cross(along, w))
                for w in (_WORLD[2], to_base, _WORLD[0])
                if np.linalg.norm(np.cross(along, w)) > _SKEW * np.linalg.norm(w)
            ),
            _WORLD[1],  # only a degenerate path along x reaches this
        )
    up = _WORLD[2] - normal[2] * normal
    if np.linalg.norm(up) < _SKEW:
        up = _WORLD[1] - normal[1] * normal
    up /= np.linalg.norm(up)
    right = _positive(np.cross(up, normal))
    return np.stack((right, up, _positive(np.cross(right, up))))


def _positive(vector: FloatArray) -> FloatArray:
    """The unit vector ±``vector`` whose largest component is positive."""
    unit = vector / np.linalg.norm(vector)
    return unit if unit[np.argmax(np.abs(unit))] > 0.0 else -unit


def _desired_path(task: Task) -> FloatArray | None:
    """The task's desired positions [m] at 721 instants, ``(721, dim)``, or None."""
    reference = getattr(task, "reference", None)
    if not isinstance(reference, CartesianReference):
        reference = getattr(task, "position", None)
    if not isinstance(reference, CartesianReference):
        return None
    return np.asarray(reference.evaluate(np.linspace(0.0, reference.duration, 721))[0])


def _spatial_figure(
    desired: FloatArray | None,
    executed: FloatArray | None,
    frames: FloatArray | None,
    times: FloatArray,
    title: str,
) -> tuple[Any, Any]:
    """The path-plane and side views of a 3-D robot, sharing their vertical axis."""
    shown = desired if desired is not None else executed
    right, up, normal = path_plane(np.zeros((1, 3)) if shown is None else shown)
    horizontal = up[2] < _SKEW  # path_plane's "up" is then the world y
    # Seen from above, a path's side view is an elevation, its vertical axis the world z.
    side = np.stack((right, normal)) if horizontal else np.stack((normal, up))
    views = ((np.stack((right, up)), "path plane"), (side, "side view"))
    drawn = [a.reshape(-1, 3) for a in (desired, executed, frames) if a is not None]
    limits = _limits([basis for basis, _ in views], np.concatenate([np.zeros((1, 3)), *drawn]))
    if not horizontal:
        shared = (min(limits[0, 1, 0], limits[1, 1, 0]), max(limits[0, 1, 1], limits[1, 1, 1]))
        limits[:, 1] = shared
    widths = limits[:, 0, 1] - limits[:, 0, 0]
    heights = limits[:, 1, 1] - limits[:, 1, 0]
    # Panels 4.4 in high at equal scales, plus room for the labels and the legend.
    width = 4.4 * float((widths / heights).sum()) + 4.2
    fig = new_figure((float(np.clip(width, 8.0, 16.0)), 5.6))
    axes = fig.subplots(1, 2, sharey=not horizontal, gridspec_kw={"width_ratios": widths})
    for ax, (basis, name), (x_limits, y_limits) in zip(axes, views, limits, strict=True):
        _draw_view(ax, basis, desired, executed, frames, times, np.zeros(3))
        # Limits fixed first, then the boxes shrink to equal scales (limits never clip).
        ax.set_xlim(*x_limits)
        ax.set_ylim(*y_limits)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(_axis_label(basis[0]))
        if ax is axes[0] or horizontal:  # a shared vertical axis is labelled once
            ax.set_ylabel(_axis_label(basis[1]))
        ax.set_title(f"{name}, seen from {_direction(np.cross(basis[0], basis[1]))}", fontsize=10)
    axes[1].legend(**_LEGEND)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig, axes[0]


def _limits(bases: list[FloatArray], points: FloatArray) -> FloatArray:
    """Axis limits [m] of each view of ``points``, ``(views, 2, 2)``, with one common margin."""
    projected = np.stack([points @ basis.T for basis in bases])  # (views, N, 2)
    low, high = projected.min(axis=1), projected.max(axis=1)
    margin = 0.06 * max(float((high - low).max()), 1e-3)
    return np.stack((low - margin, high + margin), axis=-1)


def _draw_view(
    ax: Any,
    basis: FloatArray,
    desired: FloatArray | None,
    executed: FloatArray | None,
    frames: FloatArray | None,
    times: FloatArray,
    base: FloatArray,
) -> None:
    """Paths, arms and base projected on the rows of ``basis`` ``(2, dim)`` [m]."""
    if desired is not None:
        path = desired @ basis.T
        ax.plot(path[:, 0], path[:, 1], color="0.6", lw=5, alpha=0.5, label="desired path")
    if executed is not None:
        tip = executed @ basis.T
        ax.plot(tip[:, 0], tip[:, 1], color="tab:orange", lw=1.2, label="end effector")
    if frames is not None:
        colors = matplotlib.colormaps["viridis"](np.linspace(0.0, 0.85, len(times)))
        for j, (time, frame) in enumerate(zip(times, frames @ basis.T, strict=True)):
            ax.plot(
                frame[:, 0],
                frame[:, 1],
                "-o",
                color="k" if j == 0 else colors[j],
                lw=2.6 if j == 0 else 1.5,
                ms=4,
                label=f"arm at t = {time:.2f} s" + (" (initial)" if j == 0 else ""),
                zorder=3 if j == 0 else 2,
            )
        origin = base @ basis.T
        ax.plot([origin[0]], [origin[1]], "ks", ms=9, label="base")
    ax.ticklabel_format(useOffset=False)
    ax.grid(alpha=0.3)


def _draw_planar_obstacle(ax: Any, obstacle: Obstacle) -> None:
    """One obstacle in the x-y plane, at its place at t = 0 (a moving one starts there)."""
    from matplotlib.patches import Circle, Polygon

    style = {"color": "tab:red", "alpha": 0.35, "lw": 0, "zorder": 1}
    rotation, position = obstacle.placement(0.0)
    label = obstacle.name or type(obstacle).__name__.lower()
    if isinstance(obstacle, Sphere):
        ax.add_patch(Circle(tuple(position[:2]), obstacle.radius, label=label, **style))
    elif isinstance(obstacle, Capsule):
        half = 0.5 * float(np.linalg.norm(obstacle.end - obstacle.start)) * rotation[:, 2]
        start, end = position - half, position + half  # its frame: z along the axis, centred
        axis = (end - start)[:2]
        side = np.array([-axis[1], axis[0]]) / np.linalg.norm(axis) * obstacle.radius
        corners = [start[:2] + side, end[:2] + side, end[:2] - side, start[:2] - side]
        ax.add_patch(Polygon(corners, closed=True, label=label, **style))
        for point in (start, end):
            ax.add_patch(Circle(tuple(point[:2]), obstacle.radius, **style))
    elif isinstance(obstacle, Box):
        half = 0.5 * np.asarray(obstacle.size)
        signs = np.array([[1, 1, 0], [-1, 1, 0], [-1, -1, 0], [1, -1, 0]])
        corners = (signs * half) @ rotation.T + position
        ax.add_patch(Polygon(corners[:, :2], closed=True, label=label, **style))
    elif isinstance(obstacle, HalfSpace):
        normal = np.asarray(obstacle.normal)[:2]
        along = np.array([-normal[1], normal[0]])
        point = (obstacle.point + position)[:2]
        line = np.array([point - 10.0 * along, point + 10.0 * along])
        limits = ax.get_xlim(), ax.get_ylim()
        ax.plot(line[:, 0], line[:, 1], color="tab:red", lw=2.0, alpha=0.6, label=label)
        ax.set_xlim(*limits[0])
        ax.set_ylim(*limits[1])


def _axis_label(axis: FloatArray) -> str:
    """``"y [m]"`` for a world axis, else the coordinate along the axis' direction."""
    world = np.flatnonzero(np.abs(axis) > 1.0 - 1e-9)
    if world.size:
        return f"{'xyz'[world[0]]} [m]"
    return f"along {_vector(axis)} [m]"


def _direction(axis: FloatArray) -> str:
    """``"+x"`` or ``"−z"`` for a world axis, else the direction's world components."""
    world = np.flatnonzero(np.abs(axis) > 1.0 - 1e-9)
    if world.size:
        return f"{'+' if axis[world[0]] > 0 else '−'}{'xyz'[world[0]]}"
    return _vector(axis)


def _vector(axis: FloatArray) -> str:
    """World components rounded to 2 decimals, minus signs typeset."""
    return "(" + ", ".join(f"{c:.2f}".replace("-", "−") for c in np.round(axis, 2) + 0.0) + ")"
