"""``predik robot``: the joints, frames and a frame pose of a URDF or a named model."""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from typing import TYPE_CHECKING

import click
from rich.markup import escape
from rich.table import Table

from ..exceptions import PredikError
from ..extras import robots_installed
from .common import stdout_console

if TYPE_CHECKING:  # Pinocchio is imported when the command runs (the [robots] extra)
    from ..robots.description import RobotDescription


@click.command()
@click.argument("model_or_urdf")
@click.option("--frame", default=None, help="Frame whose pose to print (default: the model's TCP).")
@click.option(
    "--frame-type",
    default=None,
    help="Type of --frame where several frames share its name: body, joint, fixed_joint, ….",
)
@click.option(
    "--q",
    "q_text",
    default=None,
    help="Configuration of the active joints [rad or m], comma-separated "
    "(default: the model's home, else mid-range).",
)
def robot(
    model_or_urdf: str, frame: str | None, frame_type: str | None, q_text: str | None
) -> None:
    """Print the joints, frames and a frame pose of MODEL_OR_URDF (a model name or a URDF file).

    What a scenario file's [robot] and [task] tables need: joint names and types with their
    bounds and units (and which bounds predik assumes), the frames grouped by the body they are
    fixed to (names shared by several frames need frame_type), and where a frame is.
    """
    if not robots_installed():
        raise click.ClickException(
            "predik robot needs Pinocchio and example-robot-data: pip install predik[robots]"
        )
    from ..robots.description import describe_robot

    q = None if q_text is None else _numbers(q_text)
    try:
        description = describe_robot(model_or_urdf, frame, q, frame_type)
    except PredikError as error:
        raise click.ClickException(str(error)) from error
    out = stdout_console()
    out.print(_joint_table(description))
    sources = description.sources
    out.print(
        escape(
            f"URDF: {description.urdf}\nbounds: position and velocity from the URDF; "
            f"acceleration: {sources['acceleration']}; jerk: {sources['jerk']}"
        ),
        style="dim",
        highlight=False,
    )
    if "assumed" in (sources["acceleration"], sources["jerk"]):
        out.print(
            escape(
                "assumed: predik's generic defaults, not the robot's; set acceleration and "
                "jerk in the [robot] table"
            ),
            highlight=False,
        )
    out.print(_frame_table(description))
    if description.ambiguous:
        out.print(
            escape(
                "* names of several frames (give frame_type with them): "
                + ", ".join(description.ambiguous)
            ),
            highlight=False,
        )
    if description.frame:
        out.print(_pose_table(description))


def _numbers(text: str) -> list[float]:
    """``"0, 0.5 -1"`` → ``[0.0, 0.5, -1.0]``; a clear error for anything else."""
    parts = [part for part in re.split(r"[,\s]+", text.strip()) if part]
    try:
        return [float(part) for part in parts]
    except ValueError as error:
        raise click.BadParameter(
            f"{text!r}: give numbers separated by commas, e.g. --q 0,0.5,-1", param_hint="--q"
        ) from error


def _range(low: float, high: float) -> str:
    """``[lo, hi]`` with 4 significant digits; ``—`` where the bound does not apply."""
    if math.isnan(low):
        return "—"
    if math.isinf(low) and math.isinf(high):
        return "unbounded"
    if low == -high:
        return f"±{high:.4g}"
    return f"[{low:.4g}, {high:.4g}]"


def _cell(bounds: tuple[float, float], unit: str) -> str:
    """A bound with its unit; ``—`` where it does not apply, ``unbounded`` where it is none."""
    text = _range(*bounds)
    return text if text in ("—", "unbounded") else f"{text} {unit}"


def _joint_table(description: RobotDescription) -> Table:
    """Joints: name, type, state, and each bound with its unit."""
    table = Table(title=escape(f"{description.name}: joints"))
    for header in ("joint", "type", "state", "position", "velocity", "acceleration", "jerk"):
        table.add_column(
            header, justify="left" if header in ("joint", "type", "state") else "right"
        )
    for joint in description.joints:
        state = joint.state + (f" {joint.mimic}" if joint.mimic else "")
        cells = [
            _cell(bounds, joint.unit(d))
            for d, bounds in enumerate(
                (joint.position, joint.velocity, joint.acceleration, joint.jerk)
            )
        ]
        table.add_row(escape(joint.name), joint.kind, escape(state), *cells)
    return table


def _frame_table(description: RobotDescription) -> Table:
    """Frames grouped by the joint that moves them."""
    table = Table(title="frames, by the body they are fixed to")
    table.add_column("body moved by joint")
    table.add_column("frames (type)")
    for group in description.frames:
        names = ", ".join(
            f"{name} ({kind})" + (" *" if name in description.ambiguous else "")
            for name, kind in group.frames
        )
        table.add_row(escape(group.joint), escape(names))
    return table


def _pose_table(description: RobotDescription) -> Table:
    """Position [m], roll-pitch-yaw [rad] and rotation matrix of the frame at q."""
    table = Table(title=escape(f"pose of {description.frame} in the world"))
    table.add_column("quantity")
    table.add_column("value", justify="right")
    table.add_row(escape("q [rad or m]"), _vector(description.q))
    table.add_row(escape("position [m]"), _vector(description.position))
    table.add_row(escape("rpy [rad]"), _vector(description.rpy))
    for i, row in enumerate(description.rotation):
        table.add_row("rotation" if i == 0 else "", _vector(row))
    return table


def _vector(values: Iterable[float]) -> str:
    """A vector with 6 significant digits, as a TOML list."""
    return escape("[" + ", ".join(f"{float(value):.6g}" for value in values) + "]")
