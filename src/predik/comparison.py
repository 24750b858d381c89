"""The paper's comparison as one call: every controller on one scenario, side by side.

:func:`compare` runs the predictive controller and the local QP at k = 1 and k = 2 and the
pseudo-inverse (velocity level), and writes into a folder

- ``metrics.json``: an array of one metrics object per run, each the same record as
  ``predik run --json`` writes (:class:`~predik.simulation.metrics.RunMetrics`; schema
  :data:`COMPARISON_SCHEMA`), followed by one :class:`FailedRun` (``controller``, ``order``,
  ``error``) per controller that could not run;
- ``metrics.md``: the same as a Markdown table (the command line's table,
  :func:`~predik.simulation.metrics.render_metrics`), and on the paper's scenario (or a
  file with ``paper_claims = true``) the paper's claims as measured factors;
- ``fig1_arm.png``: the arm along the circle (the paper's Figure 1);
- ``fig2_velocities_k1.png``, ``fig3_velocities_k2.png``, ``fig4_accelerations_k2.png``: the
  local QP (dashed magenta) against the predictive controller (solid blue), as Figures 2-4;
- ``task_error.png``: the task error of every run over time;
- ``clearance.png`` (scenarios with obstacles): every run's smallest distance over time.

``predik compare`` is a thin layer over this module.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypedDict

from .collision.avoidance import CollisionAvoidance
from .exceptions import InvalidInputError, PredikError
from .scenarios.loader import load_scenario
from .scenarios.scenario import Scenario, assumed_bounds_note, peer_baselines
from .simulation.loop import RunResult, simulate
from .simulation.metrics import METRICS_SCHEMA, TABLE_CAPTION, RunMetrics, render_metrics
from .simulation.physics import PlantOptions, make_plant

RunSpec = tuple[str, int]
"""``(controller kind, order k)``."""

DEFAULT_RUNS: tuple[RunSpec, ...] = (
    ("predictive", 1),
    ("local-qp", 1),
    ("predictive", 2),
    ("local-qp", 2),
    ("pinv", 1),
)
IGNORING_OBSTACLES = "predictive-ignoring-obstacles"
"""The predictive controller without its distance rows: added to a comparison with obstacles."""
FIGURES: tuple[str, ...] = (
    "fig1_arm.png",
    "fig2_velocities_k1.png",
    "fig3_velocities_k2.png",
    "fig4_accelerations_k2.png",
    "task_error.png",
)

ComparisonProgress = Callable[[str, int, int], None]
"""``progress(run label, cycles done, cycles total)``."""


class FailedRun(TypedDict):
    """A controller of the comparison that could not run (built or started), and why.

    Attributes:
        scenario: Scenario name.
        controller: Controller kind.
        order: k.
        error: The error it raised (a :class:`~predik.exceptions.PredikError`'s message).
    """

    scenario: str
    controller: str
    order: int
    error: str


FAILED_RUN_SCHEMA: dict[str, Any] = {
    "type": "object",
    "description": "A controller that could not run (built or started), and why.",
    "properties": {
        "scenario": {"type": "string", "description": "Scenario name."},
        "controller": {"type": "string", "description": "Controller kind."},
        "order": {"type": "integer", "description": "k: the command is q^(k)."},
        "error": {"type": "string", "description": "Why it could not run."},
    },
    "required": ["scenario", "controller", "order", "error"],
    "additionalProperties": False,
}
"""JSON Schema of a :class:`FailedRun` entry of ``metrics.json``."""

COMPARISON_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "predik compare metrics.json",
    "type": "array",
    "items": {
        "anyOf": [
            {key: value for key, value in METRICS_SCHEMA.items() if key != "$schema"},
            FAILED_RUN_SCHEMA,
        ]
    },
}
"""JSON Schema of ``metrics.json``: an array of
:data:`~predik.simulation.metrics.METRICS_SCHEMA`, one per run, then one
:data:`FAILED_RUN_SCHEMA` per controller that could not run."""


@dataclass
class ComparisonRun:
    """One run of the comparison.

    Attributes:
        kind: Controller kind (``predictive``, ``local-qp``, ``pinv``, …).
        order: k.
        result: The run's log and metrics.
    """

    kind: str
    order: int
    result: RunResult

    @property
    def label(self) -> str:
        """``"<kind> k=<order>"``, used in tables, legends and progress bars."""
        return f"{self.kind} k={self.order}"


@dataclass
class Comparison:
    """Every run of a comparison on one scenario.

    Attributes:
        scenario: The scenario.
        runs: The runs, in the order they were made.
        not_run: The runs asked for but not made, because the comparison was interrupted
            (Ctrl-C) during or before them.
        failed: The controllers that could not run (their construction or start raised a
            :class:`~predik.exceptions.PredikError`, e.g. a start pose beyond their tolerance
            or a missing package), with the error; the others ran.
    """

    scenario: Scenario
    runs: list[ComparisonRun]
    not_run: list[RunSpec] = field(default_factory=list)
    failed: list[FailedRun] = field(default_factory=list)

    def failure_note(self) -> str:
        """One line per controller that could not run ("" if every one ran)."""
        return "\n".join(
            f"{f['controller']} k={f['order']} could not run: {f['error']}" for f in self.failed
        )

    @property
    def interrupted(self) -> bool:
        """Whether Ctrl-C stopped the comparison (a run cut short, or runs not made)."""
        return bool(self.not_run) or any(run.result.interrupted for run in self.runs)

    def interruption_note(self) -> str:
        """One sentence on what an interrupted comparison covers ("" if it was not)."""
        if not self.interrupted:
            return ""
        parts = [
            f"{run.label} stopped at {run.result.metrics['duration_s']:g} s"
            for run in self.runs
            if run.result.interrupted
        ]
        if self.not_run:
            parts.append("not run: " + ", ".join(f"{kind} k={k}" for kind, k in self.not_run))
        return "Interrupted (Ctrl-C): " + "; ".join(parts) + "."

    def get(self, kind: str, order: int) -> ComparisonRun | None:
        """The run of ``kind`` at order k, or ``None`` if it was not made."""
        for run in self.runs:
            if run.kind == kind and run.order == order:
                return run
        return None

    @property
    def metrics(self) -> list[RunMetrics]:
        """One metrics object per run."""
        return [run.result.metrics for run in self.runs]


def default_runs(scenario: Scenario) -> tuple[RunSpec, ...]:
    """The runs of ``predik compare`` on a scenario.

    The scenario's ``comparison_runs``, else :data:`DEFAULT_RUNS` and the peer baselines that
    apply (pink and mink on URDF robots, when installed); on a scenario with obstacles,
    :data:`IGNORING_OBSTACLES` at each order of the predictive controller too.
    """
    runs = scenario.comparison_runs or DEFAULT_RUNS + peer_baselines(scenario)
    if scenario.collision is None:
        return runs
    ignoring = tuple((IGNORING_OBSTACLES, k) for kind, k in runs if kind == "predictive")
    return runs + ignoring


def run_comparison(
    scenario: Scenario | str,
    runs: Sequence[RunSpec] | None = None,
    *,
    duration: float | None = None,
    progress: ComparisonProgress | None = None,
    record_prediction: bool = False,
    plant: PlantOptions | None = None,
) -> Comparison:
    """Simulate every ``(kind, order)`` of ``runs`` on the scenario.

    Args:
        scenario: A :class:`Scenario`, a built-in name or the path of a TOML file.
        runs: ``(controller kind, order)`` pairs; default :func:`default_runs`.
        duration: Simulated time [s]; default the scenario's (:attr:`Scenario.run_duration`).
        progress: Called as ``progress(label, done, total)`` during each run.
        record_prediction: Log each predictive cycle's predicted positions (for the viewer's
            ghost path, :func:`~predik.simulation.simulate`).
        plant: The plant every run's commands go to (the MuJoCo plant, noise, delay);
            default the scenario's (:attr:`Scenario.plant`, the exact integrator).

    Ctrl-C (``KeyboardInterrupt``) stops the comparison: the run under way keeps its cycles
    (marked interrupted), the later ones are listed in :attr:`Comparison.not_run`. A
    controller that cannot be built or started (a :class:`~predik.exceptions.PredikError`)
    is listed in :attr:`Comparison.failed` with its error, and the comparison goes on.

    Raises:
        ScenarioError: Unknown scenario name, unreadable or malformed file.
        InvalidInputError: Unknown controller kind, unsupported order, empty ``runs``.
    """
    spec = load_scenario(scenario) if isinstance(scenario, str | Path) else scenario
    if runs is None:
        runs = default_runs(spec)
    if not runs:
        raise InvalidInputError("runs must name at least one (controller, order) pair, got none")
    comparison = Comparison(spec, [])
    for index, (kind, order) in enumerate(runs):
        label = f"{kind} k={order}"
        callback = None if progress is None else _labelled(progress, label)
        try:
            controller = spec.make_controller(kind, order)
            xi0 = spec.initial_state(order)
            robot = make_plant(
                spec.plant if plant is None else plant,
                spec.robot,
                xi0,
                controller.order,
                controller.sample_time,
            )
            result = simulate(
                controller,
                xi0,
                spec.run_duration if duration is None else duration,
                robot=robot,
                scenario=spec.name,
                progress=callback,
                range_reference=spec.range_reference,
                assumed_bounds=spec.assumed_bounds,
                record_prediction=record_prediction,
                collision=spec.collision,
            )
        except KeyboardInterrupt:  # while building a controller, before its first cycle
            comparison.not_run = list(runs[index:])
            break
        except PredikError as error:
            # Building or starting it failed (simulate raises only before its first cycle):
            # the error is reported with the results of the others.
            comparison.failed.append(
                FailedRun(scenario=spec.name, controller=kind, order=order, error=str(error))
            )
            continue
        comparison.runs.append(ComparisonRun(kind, order, result))
        if result.interrupted:
            comparison.not_run = list(runs[index + 1 :])
            break
    return comparison


def _labelled(progress: ComparisonProgress, label: str) -> Callable[[int, int], None]:
    """The simulation's ``progress(done, total)`` for one labelled run."""

    def callback(done: int, total: int) -> None:
        progress(label, done, total)

    return callback


MetricsLike = Mapping[str, Any]
"""A run's metrics as read by :func:`paper_claims` (a :class:`RunMetrics`, or parsed JSON)."""


def _metric(metrics: Sequence[MetricsLike], kind: str, order: int) -> MetricsLike | None:
    for m in metrics:
        if m["controller"] == kind and m["order"] == order:
            return m
    return None


def paper_claims(metrics: Sequence[MetricsLike]) -> dict[str, float]:
    """The paper's claims (Section 4) as measured numbers.

    Returns (entries whose runs are missing are left out):

    - ``k1_peak_acceleration_ratio``: the local QP's peak finite-difference |q̈| over the
      predictive controller's, k = 1 (Figure 2: abrupt velocity switches);
    - ``k2_local_peak_acceleration``, ``k2_predictive_peak_acceleration`` [rad/s²], k = 2;
    - ``k2_control_rms_ratio``: the local QP's control RMS over the predictive one's, k = 2;
    - ``k2_local_saturated_cycles``, ``k2_predictive_saturated_cycles``: cycles with a joint's
      acceleration at its bound, k = 2 (Figure 4).
    """
    claims: dict[str, float] = {}
    p1, l1 = _metric(metrics, "predictive", 1), _metric(metrics, "local-qp", 1)
    if p1 is not None and l1 is not None:
        claims["k1_peak_acceleration_ratio"] = (
            l1["peak"]["acceleration"] / p1["peak"]["acceleration"]
        )
    p2, l2 = _metric(metrics, "predictive", 2), _metric(metrics, "local-qp", 2)
    if p2 is not None and l2 is not None:
        claims["k2_local_peak_acceleration"] = l2["peak"]["acceleration"]
        claims["k2_predictive_peak_acceleration"] = p2["peak"]["acceleration"]
        claims["k2_control_rms_ratio"] = l2["control_rms"] / p2["control_rms"]
        if "saturated_cycles" in l2 and "saturated_cycles" in p2:
            claims["k2_local_saturated_cycles"] = float(l2["saturated_cycles"])
            claims["k2_predictive_saturated_cycles"] = float(p2["saturated_cycles"])
    return claims


def metrics_markdown(
    metrics: Sequence[RunMetrics], title: str = "", *, claims: bool = False
) -> str:
    """A Markdown table of the runs, and with ``claims`` the paper's claims as factors.

    The table is the command line's (:func:`~predik.simulation.metrics.render_metrics`) with
    its caption. The claims compare the paper's own runs (Section 4): they belong to the
    paper's scenario (:attr:`Scenario.paper_claims <predik.scenarios.Scenario.paper_claims>`).
    """
    lines = [f"## {title}", ""] if title else []
    lines += [render_metrics(metrics).to_markdown(), "", TABLE_CAPTION]
    measured = paper_claims(metrics) if claims else {}
    if measured:
        lines += ["", "Paper's claims, measured:", ""]
        if "k1_peak_acceleration_ratio" in measured:
            lines.append(
                f"- k = 1: the local QP's peak abs q̈ is "
                f"{measured['k1_peak_acceleration_ratio']:.1f} × the predictive one's."
            )
        if "k2_control_rms_ratio" in measured:
            lines.append(
                f"- k = 2: the local QP's peak abs q̈ is "
                f"{measured['k2_local_peak_acceleration']:.4g} rad/s² "
                f"(predictive: {measured['k2_predictive_peak_acceleration']:.4g} rad/s²); "
                f"its control rms is {measured['k2_control_rms_ratio']:.2f} × the predictive one's."
            )
        if "k2_local_saturated_cycles" in measured:
            lines.append(
                f"- k = 2: cycles with an acceleration at its bound: local QP "
                f"{measured['k2_local_saturated_cycles']:.0f}, predictive "
                f"{measured['k2_predictive_saturated_cycles']:.0f}."
            )
    return "\n".join(lines) + "\n"


ComparisonFile = tuple[str, Callable[[Path], None]]
"""``(file name, write(path))``: one output of a comparison, written on its own."""


def comparison_files(comparison: Comparison) -> list[ComparisonFile]:
    """The files of a comparison's folder, each with the function that writes it.

    ``metrics.json``, ``metrics.md`` and the figures of :data:`FIGURES` (a figure whose runs
    are missing is left out; each figure is drawn only when it is written). An interrupted
    comparison says so at the top of ``metrics.md`` and in every figure's title.
    """
    spec, metrics = comparison.scenario, comparison.metrics
    note = comparison.interruption_note()
    mark = " [interrupted]" if note else ""

    def write_json(path: Path) -> None:
        entries = [*metrics, *comparison.failed]
        path.write_text(json.dumps(entries, indent=2) + "\n", encoding="utf-8")

    def write_markdown(path: Path) -> None:
        text = metrics_markdown(
            metrics, title=f"{spec.name}: predictive vs local resolution", claims=spec.paper_claims
        )
        assumed = assumed_bounds_note(spec.assumed_bounds)
        if assumed:
            text += f"\n{assumed[0].upper()}{assumed[1:]}\n"
        failures = comparison.failure_note()
        if failures:
            text += "\nNot run:\n\n" + "".join(f"- {line}\n" for line in failures.splitlines())
        path.write_text(f"{note}\n\n{text}" if note else text, encoding="utf-8")

    files: list[ComparisonFile] = [("metrics.json", write_json), ("metrics.md", write_markdown)]
    if not comparison.runs:
        return files
    arm_run = comparison.get("predictive", 2) or comparison.runs[0]
    files.append(
        (
            "fig1_arm.png",
            _figure(
                lambda: _arm_figure(
                    spec,
                    arm_run,
                    f"{spec.name}: task and arm configurations ({arm_run.label})" + mark,
                )
            ),
        )
    )
    for name, order, derivative, figure_no in (
        ("fig2_velocities_k1.png", 1, 1, 2),
        ("fig3_velocities_k2.png", 2, 1, 3),
        ("fig4_accelerations_k2.png", 2, 2, 4),
    ):
        pair = [comparison.get("local-qp", order), comparison.get("predictive", order)]
        present = [(r.label, r.kind, r.result.log) for r in pair if r is not None]
        if len(present) < 2:
            continue
        what = "velocities" if derivative == 1 else "accelerations"
        title = (
            f"{spec.name}: joint {what}, k = {order} (cf. the paper's Fig. {figure_no}){mark}\n"
            "local QP dashed magenta, predictive solid blue"
        )
        files.append((name, _figure(_profiles(present, spec, derivative, title))))
    runs = [(r.label, r.kind, r.result.log) for r in comparison.runs]
    what = "pose" if spec.task.orientation_rows else "position"
    files.append(
        (
            "task_error.png",
            _figure(
                lambda: _task_errors(runs, spec, f"{spec.name}: end-effector {what} error{mark}")
            ),
        )
    )
    avoidance = spec.collision
    if avoidance is not None:
        title = f"{spec.name}: clearance of every run (smallest distance of any pair){mark}"
        files.append(("clearance.png", _figure(lambda: _clearances(runs, avoidance, title))))
    return files


def _figure(draw: Callable[[], Any]) -> Callable[[Path], None]:
    """The writer of one figure: drawn when written, saved at 130 dpi."""

    def write(path: Path) -> None:
        from .plots.files import save_figures

        save_figures([(path.name, draw())], path.parent, dpi=130)

    return write


def _arm_figure(spec: Scenario, run: ComparisonRun, title: str) -> Any:
    from .plots.arm import arm_figure

    obstacles = () if spec.collision is None else spec.collision.scene.obstacles
    return arm_figure(spec.robot, run.result.log, spec.task, title=title, obstacles=obstacles)[0]


def _profiles(
    present: list[tuple[str, str, Any]], spec: Scenario, derivative: int, title: str
) -> Callable[[], Any]:
    def draw() -> Any:
        from .plots.comparison import profile_comparison_figure

        return profile_comparison_figure(present, spec.bounds, derivative, title, spec.robot)[0]

    return draw


def _task_errors(runs: list[tuple[str, str, Any]], spec: Scenario, title: str) -> Any:
    from .plots.comparison import task_error_comparison_figure

    return task_error_comparison_figure(runs, spec.task, title=title)[0]


def _clearances(runs: list[tuple[str, str, Any]], avoidance: CollisionAvoidance, title: str) -> Any:
    from .plots.comparison import clearance_comparison_figure

    return clearance_comparison_figure(runs, avoidance, title=title)[0]


def write_comparison(comparison: Comparison, out: str | Path) -> list[Path]:
    """Write ``metrics.json``, ``metrics.md`` and the figures into ``out`` (created).

    Every file of :func:`comparison_files` is written; the command line writes them one by one
    instead, so that one that fails loses nothing else.

    Returns:
        The paths written.
    """
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, write in comparison_files(comparison):
        write(folder / name)
        written.append(folder / name)
    return written


def compare(
    scenario: Scenario | str,
    out: str | Path,
    runs: Sequence[RunSpec] | None = None,
    *,
    duration: float | None = None,
    progress: ComparisonProgress | None = None,
) -> list[RunMetrics]:
    """Run the comparison and write its files into ``out``; return the metrics of every run.

    Args:
        scenario: A :class:`Scenario`, a built-in name or the path of a TOML file.
        out: Output folder (created).
        runs: ``(controller kind, order)`` pairs; default :func:`default_runs`.
        duration: Simulated time [s]; default the scenario's (:attr:`Scenario.run_duration`).
        progress: Called as ``progress(label, done, total)`` during each run.

    Raises:
        ScenarioError: Unknown scenario name, unreadable or malformed file.
        InvalidInputError: Unknown controller kind or unsupported order.
    """
    comparison = run_comparison(scenario, runs, duration=duration, progress=progress)
    write_comparison(comparison, out)
    return comparison.metrics
