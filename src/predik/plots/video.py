"""A run as a video rendered offscreen by MuJoCo (``predik run --video``; the [mujoco] extra).

The arm of the run's log is posed in its MuJoCo model (:func:`~predik.robots.mujoco.mujoco_model`)
at every frame, the task's reference path drawn as a dotted line and the end effector's trace
behind it. MP4 (H.264) when imageio-ffmpeg is installed, else an animated GIF (Pillow); a path
ending in ``.gif`` is always a GIF. Offscreen rendering needs an OpenGL context: on a machine
without a display set ``MUJOCO_GL=egl`` (Debian: ``apt-get install libegl1 libgl1-mesa-dri``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import InvalidInputError
from ..robots.mujoco import MujocoModel, require_mujoco
from ..tasks.reference import CartesianReference
from ..tasks.task import Task
from ..validation import FloatArray, as_positive_float

try:
    import imageio_ffmpeg

    MP4_AVAILABLE = True
except ImportError:  # pragma: no cover - depends on the installation
    MP4_AVAILABLE = False

_PATH_RGBA = np.array([0.9, 0.6, 0.1, 1.0], dtype=np.float32)  # the reference: orange
_TRACE_RGBA = np.array([0.1, 0.5, 0.9, 1.0], dtype=np.float32)  # the end effector's trace


def video_format(path: Path) -> str:
    """``"gif"`` or ``"mp4"``: what :func:`render_video` writes to ``path``.

    Raises:
        InvalidInputError: An MP4 is asked for (``.mp4``) and imageio-ffmpeg is missing, or the
            suffix is neither.
    """
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return "gif"
    if suffix != ".mp4":
        raise InvalidInputError(f"--video must end in .mp4 or .gif, got {str(path)!r}")
    if not MP4_AVAILABLE:
        raise InvalidInputError(
            f"writing {str(path)!r} needs imageio-ffmpeg (pip install imageio-ffmpeg); "
            "a path ending in .gif is written with Pillow"
        )
    return "mp4"


def render_frames(
    model: MujocoModel,
    positions: FloatArray,
    sample_time: float,
    reference: FloatArray | None = None,
    *,
    fps: float = 25.0,
    size: tuple[int, int] = (480, 360),
) -> list[FloatArray]:
    """RGB frames ``(height, width, 3)`` of the arm at q every 1 / fps seconds of the run.

    Args:
        model: The robot's MuJoCo model.
        positions: q per sample [rad], ``(samples, n)``.
        sample_time: T [s] between samples.
        reference: Points of the reference path [m], ``(m, 2 or 3)``, drawn as dots.
        fps: Frames per second of simulated time (the video plays in real time).
        size: (width, height) [pixels].
    """
    require_mujoco("the video")
    import mujoco

    q = np.asarray(positions, dtype=float)
    step = max(1, round(1.0 / (as_positive_float("fps", fps) * sample_time)))
    width, height = size
    data = mujoco.MjData(model.model)
    camera = _camera(model, q, data)
    radius = 0.004 * camera.distance  # the dots' size on the screen, whatever the arm's size
    trace: list[FloatArray] = []
    frames = []
    with mujoco.Renderer(model.model, height, width) as renderer:
        for i in range(0, len(q), step):
            data.qpos[model.qpos_index] = q[i]
            mujoco.mj_forward(model.model, data)
            trace.append(data.site_xpos[model.site].copy())
            renderer.update_scene(data, camera=camera)
            if reference is not None:
                _dots(renderer.scene, _as_3d(reference), radius, _PATH_RGBA)
            _dots(renderer.scene, np.array(trace), 1.5 * radius, _TRACE_RGBA)
            frames.append(renderer.render().copy())
    return frames


def render_video(
    path: Path,
    model: MujocoModel,
    positions: FloatArray,
    sample_time: float,
    reference: FloatArray | None = None,
    *,
    fps: float = 25.0,
    size: tuple[int, int] = (480, 360),
) -> Path:
    """Write the run as an MP4 or a GIF (:func:`video_format`) and return ``path``."""
    kind = video_format(path)
    frames = render_frames(model, positions, sample_time, reference, fps=fps, size=size)
    if kind == "mp4":
        writer = imageio_ffmpeg.write_frames(
            str(path), size, fps=fps, quality=7, macro_block_size=8, output_params=["-an"]
        )
        writer.send(None)  # starts the encoder
        for frame in frames:
            writer.send(np.ascontiguousarray(frame))
        writer.close()
        return path
    from PIL import Image

    images = [Image.fromarray(frame).quantize(colors=64) for frame in frames]
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=round(1000.0 / fps),
        loop=0,
        optimize=True,
    )
    return path


def reference_path(task: Task, points: int = 400) -> FloatArray | None:
    """The task's desired positions [m] at ``points`` instants, ``(points, dim)``, or None."""
    reference = getattr(task, "reference", None)
    if not isinstance(reference, CartesianReference):
        reference = getattr(task, "position", None)
    if not isinstance(reference, CartesianReference):
        return None
    return np.asarray(reference.evaluate(np.linspace(0.0, reference.duration, points))[0])


def _as_3d(points: FloatArray) -> FloatArray:
    points = np.asarray(points, dtype=float)
    if points.shape[1] == 3:
        return points
    return np.column_stack([points, np.zeros(len(points))])  # a planar arm's x-y plane


def _camera(model: MujocoModel, q: FloatArray, data: Any) -> Any:
    """A fixed free camera that sees the whole motion: planar arms from +z, others obliquely."""
    import mujoco

    camera = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model.model, camera)
    points = []
    for i in np.linspace(0, len(q) - 1, 20).astype(int):
        data.qpos[model.qpos_index] = q[i]
        mujoco.mj_kinematics(model.model, data)
        points.append(data.xpos[1:])
    cloud = np.concatenate(points)
    centre = 0.5 * (cloud.min(axis=0) + cloud.max(axis=0))
    extent = float(np.max(cloud.max(axis=0) - cloud.min(axis=0)))
    camera.lookat[:] = centre
    planar = bool(np.allclose(cloud[:, 2], 0.0))
    camera.distance = 2.2 * extent if planar else 2.6 * extent
    camera.azimuth, camera.elevation = (90.0, -90.0) if planar else (140.0, -20.0)
    return camera


def _dots(scene: Any, points: FloatArray, radius: float, rgba: FloatArray) -> None:
    """Append spheres at ``points`` to the scene, as many as it has room for."""
    import mujoco

    size = np.array([radius, 0.0, 0.0])
    identity = np.eye(3).ravel()
    for point in points[:: max(1, len(points) // 200)]:
        if scene.ngeom >= scene.maxgeom:
            return
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, int(mujoco.mjtGeom.mjGEOM_SPHERE), size, point, identity, rgba)
        geom.emission = 0.7  # its own colour whatever the lighting
        scene.ngeom += 1
