"""Servo mode (issue 14): the Panda at k = 3 and pink on the same 90 Hz teleoperation stream.

Usage: python examples/teleop.py [OUT_DIR] [--duration SECONDS] [--tails]

Runs the built-in ``panda-teleop`` (docs/servo.md) with the predictive controller at k = 3 and
with pink at velocity level (k = 1) — pink servoing to the latest raw target, as its users run
it — and writes into OUT_DIR (default ``teleop``):

- ``teleop.png``: top, one axis of the hand against time: the raw targets of the stream, the
  reference generated from them and the end effector of both controllers; bottom, the jerk of
  both controllers, as the largest |q⃛_j| / q⃛_max,j over the joints (1: at a bound);
  docs/figures/teleop/teleop.png is a copy;
- ``metrics.md``: the metrics table of the two runs and the numbers of docs/servo.md.

With ``--tails`` it also runs the predictive controller with the zero and the viable tail on
the scenario's 4-step grid and on Table 1's, and writes ``tails.md`` (docs/servo.md).

``--duration`` cuts the runs short (for a quick check; the numbers are then not the task's).
Cycle times are wall-clock times of one run on this machine.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

import predik
from predik.comparison import metrics_markdown
from predik.plots.files import new_figure, save_figures
from predik.simulation.metrics import joint_profiles
from predik.tasks.streaming import StreamingPoseTask

AXIS = 1  # y: the axis of the largest jumps of the built-in stream
LABELS = {"predictive": "predictive k = 3", "pink": "pink k = 1"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", default="teleop")
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--tails", action="store_true")
    args = parser.parse_args()
    scenario = predik.get_builtin("panda-teleop")
    task = scenario.task
    if not isinstance(task, StreamingPoseTask):
        raise TypeError(f"panda-teleop's task is a StreamingPoseTask, got {task!r}")
    reference = task.position
    runs = {}
    for kind, order in (("predictive", 3), ("pink", 1)):
        result = predik.simulate(
            scenario.make_controller(kind, order),
            scenario.initial_state(order),
            args.duration,
            scenario=scenario.name,
            range_reference=scenario.range_reference,
            assumed_bounds=scenario.assumed_bounds,
        )
        log = result.log
        # The reference and the targets of this run (the next run replays the stream anew).
        generated = reference.evaluate(log.task_time)[0]
        targets = reference.targets(log.task_time)[0]
        hand = scenario.robot.frame_pose(log.positions)[0]
        runs[kind] = (result, generated, targets, hand)
    write(Path(args.out), scenario, runs)
    if args.tails:
        compare_tails(Path(args.out), args.duration)


def compare_tails(out: Path, duration: float | None) -> None:
    """The predictive controller with either tail, on the 4-step grid and on Table 1's."""
    from predik.scenarios.teleop import panda_teleop
    from predik.timegrid import TimeGrid

    lines = [
        "| grid, tail | levels | task error max [m] | violation q / q̇ / q̈ / q⃛ "
        "| peak q̇ / q̈ / q⃛ | range usage rms / max | cycle median [ms] |",
        "|---|---|---|---|---|---|---|",
    ]
    for grid in ("4-step", "Table 1"):
        for tail in ("zero", "viable"):
            scenario = panda_teleop(tail)
            if grid == "Table 1":
                predictive = dataclasses.replace(
                    scenario.predictive, grid=TimeGrid.table1(1e-3, tail=tail)
                )
                scenario = dataclasses.replace(scenario, predictive=predictive)
            m = predik.simulate(
                scenario.make_controller("predictive", 3),
                scenario.initial_state(3),
                duration,
                range_reference=scenario.range_reference,
            ).metrics
            v, p, r = m["violation"], m["peak"], m["range_usage"]
            levels = ", ".join(f"{k} {n}" for k, n in m["levels"].items() if n)
            lines.append(
                f"| {grid}, {tail} | {levels} | {m['task_error_max']:.3g} | "
                f"{v['position']:.3g} / {v['velocity']:.3g} / {v['acceleration']:.3g} / "
                f"{v.get('jerk', 0.0):.3g} | {p['velocity']:.3g} / {p['acceleration']:.3g} / "
                f"{p['jerk']:.4g} | {r['rms']:.3g} / {r['max']:.3g} | "
                f"{m['cycle_time_s']['median'] * 1e3:.3g} |"
            )
    text = "\n".join(lines) + "\n"
    (out / "tails.md").write_text(text, encoding="utf-8")
    print(text)


def write(out: Path, scenario: predik.Scenario, runs: dict) -> None:
    figure = new_figure((9.0, 6.5))
    top, bottom = figure.subplots(2, 1, sharex=True)
    result, generated, targets, hand = runs["predictive"]
    time = result.log.time
    axis = "xyz"[AXIS]
    top.step(time, targets[:, AXIS], where="post", color="0.6", lw=1.0, label="raw target (90 Hz)")
    top.plot(time, generated[:, AXIS], color="tab:orange", lw=2.0, label="generated reference")
    top.plot(time, hand[:, AXIS], color="tab:blue", lw=1.0, ls="--", label="hand, predictive k = 3")
    pink_hand = runs["pink"][3]
    top.plot(
        runs["pink"][0].log.time, pink_hand[:, AXIS], color="tab:red", lw=0.8, label="hand, pink"
    )
    top.set_ylabel(f"{axis} [m]")
    top.legend(loc="best", fontsize=8)
    top.set_title("panda-teleop: target, generated reference and hand")
    _, jerk_max = scenario.bounds.of(3)
    for kind, color in (("pink", "tab:red"), ("predictive", "tab:blue")):  # predictive on top
        log = runs[kind][0].log
        jerk = joint_profiles(log)[3]  # (N, n): q⃛ (k = 3) or its finite difference (k = 1)
        ratio = np.max(np.abs(jerk) / jerk_max, axis=1)
        bottom.semilogy(
            log.time[1 : 1 + ratio.size], ratio, color=color, lw=0.8, label=LABELS[kind]
        )
    bottom.axhline(1.0, color="k", ls="-.", lw=1.0, label="jerk bound")
    bottom.set_ylim(1e-4, 1e4)
    bottom.set_ylabel("max_j |q⃛_j| / q⃛_max,j")
    bottom.set_xlabel("time [s]")
    bottom.legend(loc="best", fontsize=8)
    figure.tight_layout()
    save_figures([("teleop.png", figure)], out)
    metrics = [runs[kind][0].metrics for kind in ("predictive", "pink")]
    lines = [metrics_markdown(metrics, "panda-teleop").rstrip(), ""]
    for m in metrics:
        violation = m["violation"]
        lines.append(
            f"- {m['controller']} k = {m['order']}: target error rms "
            f"{m.get('target_error_rms', float('nan')):.3g} m, max "
            f"{m.get('target_error_max', float('nan')):.3g} m; task error rms "
            f"{m['task_error_rms']:.3g} m, max {m['task_error_max']:.3g} m; violation q / q̇ / "
            f"q̈ / q⃛ {violation['position']:.3g} / {violation['velocity']:.3g} / "
            f"{violation['acceleration']:.3g} / {violation.get('jerk', 0.0):.3g}; peak q̇ / q̈ / "
            f"q⃛ {m['peak']['velocity']:.3g} / {m['peak']['acceleration']:.3g} / "
            f"{m['peak']['jerk']:.4g}; levels {m['levels']}; cycle median / p99 "
            f"{m['cycle_time_s']['median'] * 1e3:.3g} / {m['cycle_time_s']['p99'] * 1e3:.3g} ms "
            "(wall clock, this machine)"
        )
    text = "\n".join(lines) + "\n"
    (out / "metrics.md").write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
