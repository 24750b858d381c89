"""The paper's comparison as one call: every controller on one scenario, side by side.

:func:`compare` runs the predictive controller and the local QP at k = 1 and k = 2 and the
pseudo-inverse (velocity level), and writes into a folder

- ``metrics.json``: an array of one metrics object per run, each the same record as
  ``predik run --json`` writes (:class:`~predik.simulation.metrics.RunMetrics`; schema
  :data:`COMPARISON_SCHEMA`);
- ``metrics.md``: the same as a Markdown table (the command line's table,
  :func:`~predik.simulation.metrics.render_metrics`), with the paper's claims as measured
  factors;
- ``fig1_arm.png``: the arm along the circle (the paper's Figure 1);
- ``fig2_velocities_k1.png``, ``fig3_velocities_k2.png``, ``fig4_accelerations_k2.png``: the
  local QP (dashed magenta) against the predictive controller (solid blue), as Figures 2-4;
- ``task_error.png``: the task error of every run over time.

``predik compare`` is a thin layer over this module.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .exceptions import InvalidInputError
from .scenarios.loader import load_scenario
from .scenarios.scenario import Scenario, peer_baselines
from .simulation.loop import RunResult, simulate
from .simulation.metrics import METRICS_SCHEMA, RunMetrics, render_metrics

RunSpec = tuple[str, int]
"""``(controller kind, order k)``."""

DEFAULT_RUNS: tuple[RunSpec, ...] = (
    ("predictive", 1),
    ("local-qp", 1),
    ("predictive", 2),
    ("local-qp", 2),
    ("pinv", 1),
)
FIGURES: tuple[str, ...] = (
    "fig1_arm.png",
    "fig2_velocities_k1.png",
    "fig3_velocities_k2.png",
    "fig4_accelerations_k2.png",
    "task_error.png",
)

ComparisonProgress = Callable[[str, int, int], None]
"""``progress(run label, cycles done, cycles total)``."""

COMPARISON_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "predik compare metrics.json",
    "type": "array",
    "items": {key: value for key, value in METRICS_SCHEMA.items() if key != "$schema"},
}
"""JSON Schema of ``metrics.json``: an array of
:data:`~predik.simulation.metrics.METRICS_SCHEMA`, one per run."""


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
    """

    scenario: Scenario
    runs: list[ComparisonRun]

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


def run_comparison(
    scenario: Scenario | str,
    runs: Sequence[RunSpec] | None = None,
    *,
    duration: float | None = None,
    progress: ComparisonProgress | None = None,
) -> Comparison:
    """Simulate every ``(kind, order)`` of ``runs`` on the scenario.

    Args:
        scenario: A :class:`Scenario`, a built-in name or the path of a TOML file.
        runs: ``(controller kind, order)`` pairs; default :data:`DEFAULT_RUNS` plus the peer
            baselines that apply to the scenario (pink on URDF robots, when installed).
        duration: Simulated time [s]; default the task's duration.
        progress: Called as ``progress(label, done, total)`` during each run.

    Raises:
        ScenarioError: Unknown scenario name, unreadable or malformed file.
        InvalidInputError: Unknown controller kind, unsupported order, empty ``runs``.
    """
    spec = load_scenario(scenario) if isinstance(scenario, str | Path) else scenario
    if runs is None:
        runs = DEFAULT_RUNS + peer_baselines(spec)
    if not runs:
        raise InvalidInputError("runs must name at least one (controller, order) pair, got none")
    done: list[ComparisonRun] = []
    for kind, order in runs:
        controller = spec.make_controller(kind, order)
        label = f"{kind} k={order}"
        callback = None if progress is None else _labelled(progress, label)

        result = simulate(
            controller,
            spec.initial_state(order),
            duration,
            scenario=spec.name,
            progress=callback,
        )
        done.append(ComparisonRun(kind, order, result))
    return Comparison(spec, done)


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


def metrics_markdown(metrics: Sequence[RunMetrics], title: str = "") -> str:
    """A Markdown table of the runs, followed by the paper's claims as factors.

    The table is the command line's (:func:`~predik.simulation.metrics.render_metrics`).
    """
    lines = [f"## {title}", ""] if title else []
    lines += [
        render_metrics(metrics).to_markdown(),
        "",
        "Control rms: RMS of the applied command (rad/s for k = 1, rad/s² for k = 2). "
        "Peaks of derivatives above the command are backward finite differences. "
        "Violations: largest excess beyond a bound (0: none). Saturated cycles: a joint's "
        "command at its bound.",
    ]
    claims = paper_claims(metrics)
    if claims:
        lines += ["", "Paper's claims, measured:", ""]
        if "k1_peak_acceleration_ratio" in claims:
            lines.append(
                f"- k = 1: the local QP's peak abs q̈ is "
                f"{claims['k1_peak_acceleration_ratio']:.1f} × the predictive one's."
            )
        if "k2_control_rms_ratio" in claims:
            lines.append(
                f"- k = 2: the local QP's peak abs q̈ is "
                f"{claims['k2_local_peak_acceleration']:.4g} rad/s² "
                f"(predictive: {claims['k2_predictive_peak_acceleration']:.4g} rad/s²); "
                f"its control rms is {claims['k2_control_rms_ratio']:.2f} × the predictive one's."
            )
        if "k2_local_saturated_cycles" in claims:
            lines.append(
                f"- k = 2: cycles with an acceleration at its bound: local QP "
                f"{claims['k2_local_saturated_cycles']:.0f}, predictive "
                f"{claims['k2_predictive_saturated_cycles']:.0f}."
            )
    return "\n".join(lines) + "\n"


def write_comparison(comparison: Comparison, out: str | Path) -> list[Path]:
    """Write ``metrics.json``, ``metrics.md`` and the figures into ``out`` (created).

    A figure whose runs are missing from the comparison is skipped.

    Returns:
        The paths written.
    """
    from .plots.arm import arm_figure
    from .plots.comparison import profile_comparison_figure, task_error_comparison_figure
    from .plots.files import save_figures

    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    spec, written = comparison.scenario, []
    metrics = comparison.metrics
    (folder / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
    (folder / "metrics.md").write_text(
        metrics_markdown(metrics, title=f"{spec.name}: predictive vs local resolution"),
        encoding="utf-8",
    )
    written += [folder / "metrics.json", folder / "metrics.md"]
    figures: list[tuple[str, Any]] = []
    arm_run = comparison.get("predictive", 2) or comparison.runs[0]
    figures.append(
        (
            "fig1_arm.png",
            arm_figure(
                spec.robot,
                arm_run.result.log,
                spec.task,
                title=f"{spec.name}: task and arm configurations ({arm_run.label})",
            )[0],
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
            f"{spec.name}: joint {what}, k = {order} (cf. the paper's Fig. {figure_no})\n"
            "local QP dashed magenta, predictive solid blue"
        )
        figures.append(
            (name, profile_comparison_figure(present, spec.bounds, derivative, title)[0])
        )
    figures.append(
        (
            "task_error.png",
            task_error_comparison_figure(
                [(r.label, r.kind, r.result.log) for r in comparison.runs],
                spec.task,
                title=f"{spec.name}: end-effector position error",
            )[0],
        )
    )
    return written + save_figures(figures, folder, dpi=130)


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
        runs: ``(controller kind, order)`` pairs; default :data:`DEFAULT_RUNS` plus the peer
            baselines that apply to the scenario (pink on URDF robots, when installed).
        duration: Simulated time [s]; default the task's duration.
        progress: Called as ``progress(label, done, total)`` during each run.

    Raises:
        ScenarioError: Unknown scenario name, unreadable or malformed file.
        InvalidInputError: Unknown controller kind or unsupported order.
    """
    comparison = run_comparison(scenario, runs, duration=duration, progress=progress)
    write_comparison(comparison, out)
    return comparison.metrics
