"""``predik view``, and the HTML page of ``predik run --html`` and ``predik compare``."""

from __future__ import annotations

import zipfile
from importlib.util import find_spec
from pathlib import Path

import click
import numpy as np

from ..exceptions import InvalidInputError, PredikError
from ..scenarios.scenario import Scenario
from ..simulation.log import RunLog
from .common import open_scenario, scenario_inputs
from .outputs import OutputPlan, OutputWriter

VIEWER_EXTRA = 'the HTML viewer needs the [viewer] extra: pip install "predik[viewer]"'
COMPARISON_PAGE = "compare.html"


def viewer_installed() -> bool:
    """Whether MeshCat (the ``[viewer]`` extra) can be imported."""
    return find_spec("meshcat") is not None and find_spec("umsgpack") is not None


def require_viewer(option: str) -> None:
    """Stop before any run if ``option`` asks for a page and MeshCat is not installed."""
    if not viewer_installed():
        raise click.UsageError(f"{option}: {VIEWER_EXTRA}")


def run_label(log: RunLog) -> str:
    """``"<controller> k=<order>"`` of a log (``"run k=2"`` if it does not name it)."""
    return f"{log.controller or 'run'} k={log.order}"


def write_run_page(path: Path, scenario: Scenario, log: RunLog) -> Path:
    """Write the page of one run."""
    from ..viewer import RunView, save_page  # imports MeshCat

    return save_page(path, scenario, [RunView(run_label(log), log)])


def write_comparison_page(path: Path, scenario: Scenario, runs: list[tuple[str, RunLog]]) -> Path:
    """Write the page of a comparison: one robot per run, each in its colour."""
    from ..viewer import RunView, save_page  # imports MeshCat

    views = [RunView(label, log) for label, log in runs]
    return save_page(path, scenario, views, title=f"{scenario.name}: compare")


def scenario_reference(argument: str) -> str:
    """What a log keeps of the scenario argument: a built-in name, or a file's absolute path."""
    inputs = scenario_inputs(argument)
    return str(inputs[0].resolve()) if inputs else argument


@click.command()
@click.argument("log_path", metavar="LOG.npz", type=click.Path(dir_okay=False))
@click.option(
    "--html",
    "html_path",
    type=click.Path(dir_okay=False),
    required=True,
    help="Write the page here (one self-contained HTML file).",
)
@click.option(
    "--scenario",
    "scenario_name",
    default=None,
    help="The scenario the log was made on (built-in name or TOML file); default: the one "
    "the log names (predik run --log saves it).",
)
def view(log_path: str, html_path: str, scenario_name: str | None) -> None:
    """Write a page that replays LOG.npz (saved by ``predik run --log``) in 3-D.

    The page needs no network and no other file: the robot, the reference and executed
    paths, the predicted horizon (logs of predik run --log), play/pause, a time slider and the
    plots of q, q̇, q̈ with their bounds. Needs the [viewer] extra.
    """
    require_viewer("--html")
    try:
        log = load_log(log_path)
    except PredikError as error:
        raise click.ClickException(str(error)) from error
    name = scenario_name or log.scenario
    if not name:
        raise click.ClickException(
            f"{log_path}: the log does not name its scenario (a log of an older predik, or "
            "of simulate() without scenario=...); give it with --scenario NAME_OR_TOML"
        )
    spec = open_scenario(name)
    plan = OutputPlan(inputs=[*scenario_inputs(name), log_path])
    page = plan.file("--html", html_path)
    OutputWriter().write_all([("page", lambda: write_run_page(page, spec, log))])


def load_log(path: str) -> RunLog:
    """Read a log saved by ``predik run --log``.

    Raises:
        InvalidInputError: The file is missing, is not an ``.npz`` archive, or lacks a field
            of a log; the message says which.
    """
    file = Path(path)
    if not file.is_file():
        raise InvalidInputError(f"{path}: no such file; give a log saved by predik run --log")
    try:
        with np.load(file) as data:
            missing = [
                name for name in ("time", "state", "order", "sample_time") if name not in data
            ]
    except (OSError, ValueError, zipfile.BadZipFile) as error:
        raise InvalidInputError(
            f"{path}: not a log of predik run --log (.npz archive): {error}"
        ) from error
    if missing:
        raise InvalidInputError(
            f"{path}: not a log of predik run --log: it has no {', '.join(missing)}"
        )
    try:
        return RunLog.load(file)
    except (KeyError, TypeError, ValueError) as error:
        raise InvalidInputError(
            f"{path}: an incomplete log of predik run --log: {error}"
        ) from error
