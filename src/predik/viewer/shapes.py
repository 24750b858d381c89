"""MeshCat's scene objects and commands, as the viewer uses them (the ``[viewer]`` extra).

The page is MeshCat's own static export without its server: each scene command is MeshCat's
Python command object (``SetObject``, ``SetTransform``, ``SetProperty``, ``SetAnimation``),
lowered and packed with msgpack exactly as ``meshcat.Visualizer`` sends it over its socket,
and the page hands the bytes to the viewer's ``handle_command_bytearray``, as the HTML of
``Visualizer.static_html()`` does (base64 instead of its decimal lists: a third of the size).
"""

from __future__ import annotations

import base64
import io
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import PredikError
from ..validation import FloatArray

_RECURSION_LIMIT = sys.getrecursionlimit()
try:
    with warnings.catch_warnings():
        # meshcat/__init__ imports its ZMQ server, whose pyzmq import warns (the page uses
        # neither): that one warning only, so that any other still shows.
        warnings.filterwarnings(
            "ignore", message="zmq.eventloop.ioloop is deprecated", category=DeprecationWarning
        )
        import meshcat.animation as mc_animation
        import meshcat.commands as mc_commands
        import meshcat.geometry as mc_geometry
        import umsgpack
        from meshcat.path import Path as MeshcatPath
except ModuleNotFoundError as error:  # pragma: no cover - the extra is installed in CI
    if error.name not in ("meshcat", "umsgpack"):
        raise
    raise PredikError('the viewer needs MeshCat: pip install "predik[viewer]" (meshcat)') from error
finally:
    # meshcat's import (through IPython) raises the process's recursion limit to 3000; a
    # library should not change it for its caller.
    sys.setrecursionlimit(_RECURSION_LIMIT)

MESH_GREY = 0xB0B0B0  # a mesh without materials of its own and no colour asked

SceneObject = Any
"""A MeshCat object (``meshcat.geometry.Object`` or :class:`MeshFileObject`): MeshCat has no
type hints."""


def viewer_javascript() -> str:
    """MeshCat's viewer bundle (three.js, dat.gui, msgpack, the loaders), to inline."""
    path = Path(mc_geometry.__file__).parent / "viewer" / "dist" / "main.min.js"
    return path.read_text(encoding="utf-8")


def scene_path(*parts: str) -> Any:
    """A MeshCat scene path ``/parts[0]/parts[1]/…``."""
    return MeshcatPath(tuple(parts))


def MeshMaterial(color: int, opacity: float = 1.0) -> Any:
    """A Phong material of colour ``0xRRGGBB``, translucent if ``opacity < 1``."""
    return mc_geometry.MeshPhongMaterial(
        color=int(color), opacity=float(opacity), transparent=opacity < 1.0
    )


def Box(lengths: list[float], material: Any) -> SceneObject:
    """A box of side lengths ``[x, y, z]`` [m], centred on its frame."""
    return mc_geometry.Mesh(mc_geometry.Box([float(v) for v in lengths]), material)


def Cylinder(height: float, radius: float, material: Any) -> SceneObject:
    """A cylinder along its frame's y axis (MeshCat's convention), centred on its frame."""
    return mc_geometry.Mesh(mc_geometry.Cylinder(float(height), float(radius)), material)


def Sphere(radius: float, material: Any) -> SceneObject:
    """A sphere centred on its frame."""
    return mc_geometry.Mesh(mc_geometry.Sphere(float(radius)), material)


def Polyline(points: FloatArray, color: int, opacity: float = 1.0) -> SceneObject:
    """A line through ``points`` ``(m, 3)`` [m] (one pixel wide: WebGL draws no wider)."""
    vertices = np.ascontiguousarray(np.asarray(points, dtype=np.float32).T)  # MeshCat: (3, m)
    material = mc_geometry.LineBasicMaterial(
        color=int(color), opacity=float(opacity), transparent=opacity < 1.0
    )
    return mc_geometry.Line(mc_geometry.PointsGeometry(vertices), material)


class MeshFileObject(mc_geometry.Object):  # type: ignore[misc]  # MeshCat has no type hints
    """A mesh file inlined as MeshCat's ``_meshfile_object``, with its own materials.

    MeshCat's viewer parses the file with three.js's loader; a COLLADA file keeps its
    materials (``_meshfile_geometry``, what MeshCat's Python ``DaeMeshGeometry`` makes,
    would merge them into one). With ``color``, an STL or OBJ mesh gets that colour instead.

    Args:
        data: The file's bytes.
        mesh_format: ``"dae"``, ``"stl"`` or ``"obj"``.
        color: ``0xRRGGBB``, or None for the file's own materials.
    """

    def __init__(self, data: bytes, mesh_format: str, color: int | None = None) -> None:
        mc_geometry.SceneElement.__init__(self)  # a fresh uuid; no geometry or material
        self.data, self.format, self.color = data, mesh_format, color

    def lower(self) -> dict[str, Any]:
        """The three.js JSON of the object, as MeshCat's ``SetObject`` sends it."""
        if self.color is not None or self.format == "stl":
            # One material of ours (STL has none of its own): MeshCat's mesh geometries.
            if self.format == "stl":
                geometry = mc_geometry.StlMeshGeometry.from_stream(io.BytesIO(self.data))
            else:
                geometry = mc_geometry.MeshGeometry(self.data.decode("utf-8"), self.format)
            color = MESH_GREY if self.color is None else self.color
            lowered: dict[str, Any] = mc_geometry.Mesh(geometry, MeshMaterial(color)).lower()
            return lowered
        return {
            "metadata": {"version": 4.5, "type": "Object"},
            "geometries": [],
            "materials": [],
            "object": {
                "uuid": self.uuid,
                "type": "_meshfile_object",
                "format": self.format,
                "data": self.data.decode("utf-8"),
                "resources": {},
            },
        }


def set_object(path: Any, shape: SceneObject) -> bytes:
    """The packed ``set_object`` command."""
    return _pack(mc_commands.SetObject(shape, path=path))


def set_transform(path: Any, matrix: FloatArray) -> bytes:
    """The packed ``set_transform`` command (``matrix`` ``(4, 4)``)."""
    return _pack(mc_commands.SetTransform(np.asarray(matrix, dtype=float), path))


def set_property(path: Any, key: str, value: Any) -> bytes:
    """The packed ``set_property`` command."""
    return _pack(mc_commands.SetProperty(key, value, path))


def set_animation(tracks: dict[Any, tuple[FloatArray, FloatArray]], fps: float) -> bytes:
    """The packed ``set_animation`` command: each path's poses at its keyframes.

    Args:
        tracks: Scene path to ``(frames, poses)``: keyframe numbers ``(F,)`` (time = frame /
            fps) and the poses ``(F, 4, 4)`` at them.
        fps: Frames per second of the keyframe numbers.
    """
    animation = mc_animation.Animation(default_framerate=fps)
    for path, (frames, poses) in tracks.items():
        times = [float(f) for f in frames]
        clip = mc_animation.AnimationClip(fps=fps)
        positions = poses[:, :3, 3].tolist()
        quaternions = _quaternions_xyzw(poses[:, :3, :3]).tolist()
        clip.tracks["position"] = mc_animation.AnimationTrack(
            "position", "vector3", times, positions
        )
        clip.tracks["quaternion"] = mc_animation.AnimationTrack(
            "quaternion", "quaternion", times, quaternions
        )
        animation.clips[path] = clip
    # play=False: the page starts it (or seeks, for a screenshot), see page.py.
    return _pack(mc_commands.SetAnimation(animation, play=False, repetitions=1))


def _quaternions_xyzw(R: FloatArray) -> FloatArray:
    """Unit quaternions ``(…, 4)`` as three.js stores them, ``[x, y, z, w]``, of rotations.

    Shepperd's method, vectorised: the largest of w², x², y², z² picks the stable formula.
    """
    m = R.reshape(-1, 3, 3)
    t = np.stack(
        (
            1 + m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2],
            1 + m[:, 0, 0] - m[:, 1, 1] - m[:, 2, 2],
            1 - m[:, 0, 0] + m[:, 1, 1] - m[:, 2, 2],
            1 - m[:, 0, 0] - m[:, 1, 1] + m[:, 2, 2],
        ),
        axis=1,
    )
    pick = np.argmax(t, axis=1)
    s = 0.5 / np.sqrt(np.maximum(t[np.arange(len(m)), pick], 1e-300))
    w = np.empty(len(m))
    x, y, z = np.empty(len(m)), np.empty(len(m)), np.empty(len(m))
    d21, d02, d10 = m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1]
    s21, s02, s10 = m[:, 2, 1] + m[:, 1, 2], m[:, 0, 2] + m[:, 2, 0], m[:, 1, 0] + m[:, 0, 1]
    tp = t[np.arange(len(m)), pick]
    for case, (wc, xc, yc, zc) in enumerate(
        (
            (tp * s, d21 * s, d02 * s, d10 * s),
            (d21 * s, tp * s, s10 * s, s02 * s),
            (d02 * s, s10 * s, tp * s, s21 * s),
            (d10 * s, s02 * s, s21 * s, tp * s),
        )
    ):
        sel = pick == case
        w[sel], x[sel], y[sel], z[sel] = wc[sel], xc[sel], yc[sel], zc[sel]
    q = np.stack((x, y, z, w), axis=1)
    return q.reshape(*R.shape[:-2], 4)


def _pack(command: Any) -> bytes:
    packed: bytes = umsgpack.packb(command.lower())
    return packed


def encode(data: bytes) -> str:
    """Base64 text of bytes (how the page carries the commands and arrays)."""
    return base64.b64encode(data).decode("ascii")
