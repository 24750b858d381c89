"""One self-contained HTML page that replays runs in 3-D: MeshCat's viewer, inlined.

The page holds, with nothing to fetch:

- MeshCat's viewer bundle (three.js; :func:`~predik.viewer.shapes.viewer_javascript`);
- the scene as MeshCat commands (``#predik-scene``): each run's robot (URDF meshes inlined, or
  the planar arm's links), the reference path, each run's executed end-effector path, the
  obstacles given, the ghost path of the horizon, and one animation of every part's pose:
  MeshCat's play/pause and time slider (its "Animations" panel);
- the data of every run (``#predik-data``): the time and **every sample's configuration q**
  (float64, base64), the level of each cycle, the keyframes' sample numbers and each
  keyframe's predicted end-effector path (float32);
- the plots of q, q̇, q̈ of every joint with their bounds (inline SVG) and a time cursor.

The animation's keyframes are every ``stride``-th sample (``stride = round(1 / (frame_rate
T))``, every sample if the run is slower than ``frame_rate``) and the last one: three.js
interpolates between them, and a screen shows no more than 60 frames a second. The page still
holds every sample's configuration in its data block, which the tests check against the log.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from ..collision.shapes import Box as CollisionBox
from ..collision.shapes import Capsule as CollisionCapsule
from ..collision.shapes import HalfSpace, rotation_onto_z
from ..collision.shapes import Obstacle as CollisionObstacle
from ..collision.shapes import Sphere as CollisionSphere
from ..cycle.ladder import Level
from ..exceptions import InvalidInputError
from ..robots.base import Robot
from ..scenarios.scenario import Scenario
from ..simulation.log import RunLog
from ..tasks.reference import CartesianReference
from ..tasks.task import Task
from ..validation import FloatArray
from . import shapes
from .drawing import Drawing, points_3d, robot_drawing
from .plots import profiles_svg
from .script import SCRIPT, STYLE

DEFAULT_FRAME_RATE = 50.0  # [frames/s] of the animation's keyframes
PALETTE = (0x1F77B4, 0xD62728, 0x9467BD, 0x8C564B, 0xE377C2, 0x7F7F7F, 0x17BECF, 0xBCBD22)
REFERENCE_COLOR = 0x2CA02C
GHOST_COLOR = 0xE000E0
ROOT = "predik"


@dataclass(frozen=True)
class Obstacle:
    """A fixed shape of the scene, drawn translucent red.

    A scenario's obstacles are drawn by :func:`scenario_obstacles`; ``build_page`` also takes
    shapes of one's own.

    Attributes:
        name: Its name in the scene tree.
        kind: ``"box"`` (``size`` = side lengths [m], 3 values), ``"sphere"`` (radius [m])
            or ``"cylinder"`` (``[height, radius]`` [m], along the pose's y axis, MeshCat's).
        size: See ``kind``.
        pose: World pose of its centre, ``(4, 4)``.
    """

    name: str
    kind: str
    size: tuple[float, ...]
    pose: FloatArray

    def shape(self) -> shapes.SceneObject:
        """The MeshCat object.

        Raises:
            InvalidInputError: On an unknown kind or a size of the wrong length.
        """
        material = shapes.MeshMaterial(0xD62728, opacity=0.4)
        expected = {"box": 3, "sphere": 1, "cylinder": 2}
        if self.kind not in expected:
            raise InvalidInputError(
                f"obstacle {self.name!r}: kind must be box, sphere or cylinder, got {self.kind!r}"
            )
        if len(self.size) != expected[self.kind]:
            raise InvalidInputError(
                f"obstacle {self.name!r}: a {self.kind} has {expected[self.kind]} size values, "
                f"got {len(self.size)}"
            )
        if self.kind == "box":
            return shapes.Box(list(self.size), material)
        if self.kind == "sphere":
            return shapes.Sphere(self.size[0], material)
        return shapes.Cylinder(self.size[0], self.size[1], material)


PLANE_SIZE = 3.0  # [m]: a half-space is drawn as a square of this side, 5 mm thick


def scenario_obstacles(scenario: Scenario, t: float = 0.0) -> tuple[Obstacle, ...]:
    """The drawn shapes of the scenario's obstacles (:attr:`Scenario.collision`) at time t.

    A sphere is a sphere, a box a box; a capsule a cylinder and two spheres (``<name>/axis``,
    ``/start``, ``/end``); a half-space a thin square (``PLANE_SIZE``) on its plane.
    """
    avoidance = scenario.collision
    if avoidance is None:
        return ()
    return tuple(
        shape
        for index, obstacle in enumerate(avoidance.scene.obstacles)
        for shape in _obstacle_shapes(obstacle, obstacle.name or f"obstacle {index + 1}", t)
    )


def _obstacle_shapes(obstacle: CollisionObstacle, name: str, t: float) -> list[Obstacle]:
    """The shapes that draw one obstacle at time t (its placement then)."""
    rotation, position = obstacle.placement(t)
    frame = np.eye(4)
    frame[:3, :3], frame[:3, 3] = rotation, position
    if isinstance(obstacle, CollisionSphere):
        return [Obstacle(name, "sphere", (obstacle.radius,), frame)]
    if isinstance(obstacle, CollisionBox):
        return [Obstacle(name, "box", tuple(float(x) for x in obstacle.size), frame)]
    if isinstance(obstacle, CollisionCapsule):  # the frame's z runs along the axis
        length = float(np.linalg.norm(obstacle.end - obstacle.start))
        ends = []
        for suffix, offset in (("start", -0.5 * length), ("end", 0.5 * length)):
            shifted = frame.copy()
            shifted[:3, 3] = position + offset * rotation[:, 2]
            ends.append(Obstacle(f"{name}/{suffix}", "sphere", (obstacle.radius,), shifted))
        along = frame.copy()  # MeshCat's cylinder runs along y: turn y onto the axis (z)
        along[:3, :3] = rotation @ np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
        return [Obstacle(f"{name}/axis", "cylinder", (length, obstacle.radius), along), *ends]
    if isinstance(obstacle, HalfSpace):
        square = np.eye(4)
        square[:3, :3] = rotation_onto_z(np.asarray(obstacle.normal))
        square[:3, 3] = obstacle.point + position - 0.0025 * np.asarray(obstacle.normal)
        return [Obstacle(name, "box", (PLANE_SIZE, PLANE_SIZE, 0.005), square)]
    raise InvalidInputError(f"obstacle {name!r}: no drawing for a {type(obstacle).__name__}")


def _moving_obstacle_tracks(scenario: Scenario, times: FloatArray) -> dict[str, FloatArray]:
    """The poses at ``times`` of every drawn shape of a moving obstacle, ``{name: (F, 4, 4)}``."""
    avoidance = scenario.collision
    if avoidance is None:
        return {}
    tracks = {}
    for index, obstacle in enumerate(avoidance.scene.obstacles):
        if obstacle.motion is None:
            continue
        name = obstacle.name or f"obstacle {index + 1}"
        drawn = [_obstacle_shapes(obstacle, name, float(t)) for t in times]
        for k, shape in enumerate(drawn[0]):
            tracks[shape.name] = np.array([at[k].pose for at in drawn])
    return tracks


@dataclass(frozen=True)
class RunView:
    """A run to show.

    Attributes:
        label: Its name on the page (``"predictive k=2"``).
        log: The run's log (:attr:`RunLog.prediction` gives the ghost path, if recorded).
    """

    label: str
    log: RunLog


def build_page(
    scenario: Scenario,
    runs: Sequence[RunView],
    *,
    title: str | None = None,
    frame_rate: float = DEFAULT_FRAME_RATE,
    obstacles: Sequence[Obstacle] | None = None,
    meshes: str | None = None,
) -> str:
    """The HTML page of ``runs`` on ``scenario`` (see the module docstring).

    Args:
        scenario: What the runs were made on (its robot, task and bounds are drawn).
        runs: One run (``predik run``, ``predik view``) or several (``predik compare``: one
            robot per run, each in its colour).
        title: The page's title; default the scenario's name and the runs' labels.
        frame_rate: Keyframes per second of run time [1/s].
        obstacles: Shapes to draw; default :func:`scenario_obstacles`.
        meshes: A URDF robot's ``"visual"`` or ``"collision"`` meshes; default visual for one
            run and collision (0.1 MB instead of 10 for the Panda) for several.

    Raises:
        InvalidInputError: No run, a run whose joints, sample time or samples do not match the
            scenario, a non-positive frame rate.
    """
    if not runs:
        raise InvalidInputError("build_page needs at least one run, got none")
    if not (math.isfinite(frame_rate) and frame_rate > 0.0):
        raise InvalidInputError(f"frame_rate must be a positive number, got {frame_rate!r}")
    for run in runs:
        _check_log(scenario, run)
    several = len(runs) > 1
    robot = scenario.robot
    drawing_kind = meshes or ("collision" if several else "visual")
    commands: list[bytes] = []
    tracks: dict[Any, tuple[FloatArray, FloatArray]] = {}
    run_data = []
    executed_all = []
    for index, run in enumerate(runs):
        color = PALETTE[index % len(PALETTE)]
        drawing = robot_drawing(robot, drawing_kind, color if several else None)
        log = run.log
        T = log.sample_time
        stride = max(1, round(1.0 / (frame_rate * T)))
        last = log.positions.shape[0] - 1
        frames = np.unique(np.append(np.arange(0, last + 1, stride), last))
        base = (ROOT, "runs", str(index))
        poses = drawing.poses(log.positions[frames])  # (F, P, 4, 4)
        for p, part in enumerate(drawing.parts):
            node = shapes.scene_path(*base, "robot", part.name)
            commands.append(shapes.set_object(node.append("shape"), part.shape))
            commands.append(shapes.set_transform(node.append("shape"), part.offset))
            commands.append(shapes.set_transform(node, poses[0, p]))
            tracks[node] = (frames, poses[:, p])
        executed = points_3d(robot.position(log.positions))
        executed_all.append(executed)
        # Translucent, so three.js draws it after the (opaque) reference it lies on: visible.
        commands.append(
            shapes.set_object(
                shapes.scene_path(*base, "executed"),
                shapes.Polyline(executed, color, opacity=0.95),
            )
        )
        ghost = _ghost_paths(robot, log, frames, executed)
        prediction_path = [*base, "prediction"]
        if ghost is not None:
            ghost_color = color if several else GHOST_COLOR
            commands.append(
                shapes.set_object(
                    shapes.scene_path(*prediction_path),
                    shapes.Polyline(ghost[0], ghost_color, opacity=0.9),
                )
            )
        run_data.append(
            {
                "label": run.label,
                "color": f"#{color:06x}",
                "order": log.order,
                "controller": log.controller,
                "samples": int(log.positions.shape[0]),
                "time": shapes.encode(np.ascontiguousarray(log.time, dtype="<f8").tobytes()),
                "q": shapes.encode(np.ascontiguousarray(log.positions, dtype="<f8").tobytes()),
                "level": shapes.encode(np.asarray(log.level, dtype=np.uint8).tobytes()),
                "frames": frames.tolist(),
                "prediction": None
                if ghost is None
                else shapes.encode(np.ascontiguousarray(ghost, dtype="<f4").tobytes()),
                "prediction_points": 0 if ghost is None else int(ghost.shape[1]),
                "prediction_path": prediction_path,
                "robot_path": [*base, "robot"],
                "executed_path": [*base, "executed"],
            }
        )
    reference = _reference_path(scenario.task)
    if reference is not None:
        commands.append(
            shapes.set_object(
                shapes.scene_path(ROOT, "reference"), shapes.Polyline(reference, REFERENCE_COLOR)
            )
        )
    for obstacle in scenario_obstacles(scenario) if obstacles is None else obstacles:
        node = shapes.scene_path(ROOT, "obstacles", *obstacle.name.split("/"))
        commands.append(shapes.set_object(node, obstacle.shape()))
        commands.append(shapes.set_transform(node, obstacle.pose))
    if obstacles is None:  # the scenario's moving obstacles follow their trajectories
        keyframes = np.unique(np.concatenate([entry["frames"] for entry in run_data]))
        T = runs[0].log.sample_time
        for name, poses in _moving_obstacle_tracks(scenario, keyframes * T).items():
            tracks[shapes.scene_path(ROOT, "obstacles", *name.split("/"))] = (keyframes, poses)
    points = np.concatenate([*executed_all, *([] if reference is None else [reference])])
    T = runs[0].log.sample_time  # every run's (checked against the scenario's)
    commands.append(shapes.set_animation(tracks, 1.0 / T))
    plot = profiles_svg(
        [run.log for run in runs],
        [run.label for run in runs],
        [entry["color"] for entry in run_data],
        scenario.bounds,
    )
    data = {
        "format": "predik-view 1",
        "scenario": scenario.name,
        "joints": scenario.bounds.n_joints,
        "sample_time": T,
        "duration": float(max(run.log.time[-1] for run in runs)),
        "levels": {int(level): level.name.lower() for level in Level},
        "runs": run_data,
        "plot": {"columns": plot.columns, "time_range": plot.time_range},
        "camera": _camera(points, drawing),
    }
    heading = title or f"{scenario.name}: " + ", ".join(run.label for run in runs)
    return _html(heading, scenario, runs, run_data, data, commands, plot.svg)


def save_page(
    path: str | PathLike[str], scenario: Scenario, runs: Sequence[RunView], **options: Any
) -> Path:
    """Write :func:`build_page` to ``path`` (UTF-8) and return the path."""
    target = Path(path)
    target.write_text(build_page(scenario, runs, **options), encoding="utf-8")
    return target


def _check_log(scenario: Scenario, run: RunView) -> None:
    log = run.log
    n = scenario.bounds.n_joints
    if log.positions.ndim != 2 or log.positions.shape[1] != n:
        raise InvalidInputError(
            f"run {run.label!r}: its log has {log.positions.shape[-1]} joints, the scenario "
            f"{scenario.name!r} {n}: the log is of another robot"
        )
    if not math.isclose(log.sample_time, scenario.sample_time, rel_tol=1e-12):
        raise InvalidInputError(
            f"run {run.label!r}: its sample time {log.sample_time} s differs from the scenario "
            f"{scenario.name!r}'s {scenario.sample_time} s: the log is of another scenario"
        )
    if log.positions.shape[0] < 2:
        raise InvalidInputError(f"run {run.label!r}: its log has no cycle to show")


def _ghost_paths(
    robot: Robot, log: RunLog, frames: FloatArray, executed: FloatArray
) -> FloatArray | None:
    """Per keyframe, the end effector now and at t + τ_i as predicted, ``(F, p + 1, 3)``.

    The prediction of cycle i (made at sample i); the last sample has no cycle of its own and
    shows the last cycle's. NaN where a cycle has no prediction (a fault).
    """
    if log.prediction is None or log.prediction.shape[0] == 0:
        return None
    cycles = np.minimum(frames, log.prediction.shape[0] - 1)
    predicted = log.prediction[cycles]  # (F, p, n)
    out = np.full((frames.size, predicted.shape[1] + 1, 3), np.nan)
    valid = np.isfinite(predicted).all(axis=(1, 2))
    if valid.any():
        out[valid, 1:] = points_3d(robot.position(predicted[valid]))
        out[valid, 0] = executed[frames[valid]]
    return out


def _reference_path(task: Task) -> FloatArray | None:
    """The task's desired positions [m] at 721 instants, ``(721, 3)``, or None."""
    reference = getattr(task, "reference", None)
    if not isinstance(reference, CartesianReference):
        reference = getattr(task, "position", None)
    if not isinstance(reference, CartesianReference):
        return None
    positions = reference.evaluate(np.linspace(0.0, reference.duration, 721))[0]
    return points_3d(np.asarray(positions))


def _camera(points: FloatArray, drawing: Drawing) -> dict[str, list[float]]:
    """Where the camera looks from and at (world [m]): above a planar arm, obliquely at a 3-D one.

    The page's script sets MeshCat's camera and its orbit target from these.
    """
    finite = points[np.isfinite(points).all(axis=1)]
    low, high = finite.min(axis=0), finite.max(axis=0)
    if drawing.spatial:
        low, high = np.minimum(low, [low[0], low[1], 0.0]), high  # the floor in view
        centre = 0.5 * (low + high)
        size = max(float(np.max(high - low)), 0.3)
        direction = np.array([1.0, 0.6, 0.8])
        distance = 1.7 * size
    else:
        # The arm's base (the origin) and the path in view, from above (tilted a little:
        # the orbit camera cannot look straight down its up axis).
        low, high = np.minimum(low, 0.0), np.maximum(high, 0.0)
        centre = 0.5 * (low + high)
        size = float(np.max(high - low))
        direction = np.array([0.0, -0.05, 1.0])
        distance = 0.85 * size
    position = centre + direction / np.linalg.norm(direction) * distance
    return {"target": centre.tolist(), "position": position.tolist()}


def _json_script(element_id: str, value: Any) -> str:
    """A JSON ``<script>`` block; ``<``, ``>`` and ``&`` escaped so no text can end it."""
    text = json.dumps(value, separators=(",", ":"))
    text = text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    return f'<script type="application/json" id="{element_id}">{text}</script>'


def _html(
    heading: str,
    scenario: Scenario,
    runs: Sequence[RunView],
    run_data: list[dict[str, Any]],
    data: dict[str, Any],
    commands: list[bytes],
    svg: str,
) -> str:
    legend = "".join(
        f'<span><i style="background:{entry["color"]}"></i>{html.escape(entry["label"])}</span>'
        for entry in run_data
    )
    ghost = (
        "magenta: the horizon the cycle predicts"
        if len(runs) == 1
        else "each run's colour: its path and predicted horizon"
    )
    notes = (
        f"green: the reference path; {ghost}. "
        "Play, pause and the time slider: the Animations panel (top right). "
        f"{len(runs[0].log.time)} samples of T = {runs[0].log.sample_time:g} s per run; "
        "all of them are in this page."
    )
    return "\n".join(
        [
            "<!DOCTYPE html>",
            '<html lang="en">',
            "<head>",
            '<meta charset="utf-8">',
            f"<title>predik · {html.escape(heading)}</title>",
            f"<style>{STYLE}</style>",
            "</head>",
            "<body>",
            f"<header><b>predik</b> · {html.escape(heading)}"
            f'<span id="predik-status"></span></header>',
            '<div id="meshcat-pane"></div>',
            f'<div class="predik-legend" style="margin:6px 12px">{legend}</div>',
            f'<div id="predik-plots">{svg}</div>',
            f"<footer>{html.escape(notes)} Scene: MeshCat. Scenario: "
            f"{html.escape(scenario.description)}</footer>",
            f"<script>{shapes.viewer_javascript()}</script>",
            _json_script("predik-data", data),
            _json_script("predik-scene", [shapes.encode(c) for c in commands]),
            f"<script>{SCRIPT}</script>",
            "</body>",
            "</html>",
            "",
        ]
    )
