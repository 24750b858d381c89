"""The viable tail against the zero tail (issue 13), and a joint driven onto its position limit.

Usage: python examples/viable_tail.py [OUT_DIR] [--duration SECONDS]

Prints and writes OUT_DIR/viable_tail.md (default OUT_DIR: viable-tail):

- a-c. ``paper-planar4`` at k = 2 and k = 1: the built-in, the trapezoid's acceleration phase
  0.3 s and 1.0 s instead of 0.5 s, and the start from the other branch of configurations
  (the elbows the other way);
- d. ``panda-circle`` on Table 1's grid and on its 4-step grid, the same with joint 4's range
  narrowed so that the circle pulls it onto its lower limit, and ``ur5-line`` (these need the
  [robots] extra; skipped without it);

each with the zero and the viable tail, with predik's DAQP primal tolerance (1e-9) and with
DAQP's own 1e-6 (which lets a bound be exceeded by ~3e-7 rad where a joint rests on it). Then the
joint-limit demonstration: a 3-link arm whose base joint the path pulls onto its upper limit,
run by the predictive controller and by the local QP (k = 2); OUT_DIR/joint_limit.png shows
that joint's q, q̇, q̈ (docs/figures/viable-tail/joint_limit.png is a copy).

``--duration`` cuts every run short (for a quick check; the numbers are then not the task's).
Cycle times are of one run on this machine: compare them within one table only.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Iterator, Sequence
from importlib.util import find_spec
from pathlib import Path
from typing import Any

import numpy as np

import predik
from predik.controllers.tuning import Tuning
from predik.plots.files import new_figure, save_figures
from predik.robots.initial import bounded_step
from predik.scenarios.scenario import Scenario
from predik.simulation.metrics import joint_profiles
from predik.timegrid import Tail

LOOSE = {"primal_tol": 1e-6}
"""DAQP's own primal tolerance (predik's default is 1e-9): a joint resting on a bound may
exceed it by ~3e-7 rad."""
TOLERANCES: tuple[tuple[str, dict[str, float]], ...] = (("1e-9", {}), ("1e-6", LOOSE))

# The joint-limit demonstration: a 3-link arm (unit links) whose base joint may turn 0.5 rad;
# the path would take it to 0.7 rad (measured with a wide range), so it meets its limit at
# about 2.2 s and stays there while the other two joints draw the rest of the line. With Table
# 1's grid the viable tail stops it 1.8 mrad short, for good: the plan keeps that gap to end
# its 30 ms control horizon with some velocity toward the limit (the braking row q + c1 q̇ ≤
# q_max is active), which the zero input after it turns into a predicted coast through the
# limit that no row forbids any more and that the joint-range cost rewards; its first input is
# zero, so the joint never moves on. With the 4-step grid (control horizon 512 ms) that coast
# weighs little and the joint rests on the limit.
LIMIT_Q0 = (0.0, 1.2, 1.2)  # [rad]: start, also the posture q̄ of the joint-range cost
LIMIT_END = (0.8, 1.2, 1.2)  # [rad]: the line ends where this configuration puts the hand
LIMIT_UPPER = 0.5  # [rad]: upper limit of joint 1
LIMIT_TASK = 3.0  # [s]: the line, trapezoidal speed with 0.5 s acceleration phase
LIMIT_RUN = 4.0  # [s]: 1 s at rest after the line, to see the joint settle
BANDS = (1e-3, 5e-3)  # [rad]: "at the limit" is within this of it (two readings)
STILL = 1e-5  # [rad/s]: slower than this the joint is at rest (no velocity reversal counted)


def with_tail(scenario: Scenario, tail: Tail, settings: dict[str, float]) -> Scenario:
    """The scenario with the predictive grid's ``tail`` and the DAQP ``settings`` everywhere.

    The settings go to both the tuning and the predictive configuration: a scenario refuses
    the two disagreeing.
    """
    grid = dataclasses.replace(scenario.predictive.grid, tail=tail)
    return dataclasses.replace(
        scenario,
        tuning=dataclasses.replace(scenario.tuning, solver_settings=dict(settings)),
        predictive=dataclasses.replace(
            scenario.predictive, grid=grid, solver_settings=dict(settings)
        ),
    )


def with_grid(scenario: Scenario, grid: predik.TimeGrid) -> Scenario:
    """The scenario with another predictive grid."""
    return dataclasses.replace(
        scenario, predictive=dataclasses.replace(scenario.predictive, grid=grid)
    )


def mirrored_start(scenario: Scenario) -> np.ndarray:
    """The built-in's q0 reflected across the line from the base to the start point [rad].

    Reflecting a planar configuration across the line through the base at angle φ turns q1
    into 2φ − q1 and negates the other joints: the same hand position, the elbows the other
    way. A few Gauss-Newton steps within the bounds then remove the rounding.
    """
    robot, bounds = scenario.robot, scenario.bounds
    target = robot.position(scenario.q0)
    q = -np.asarray(scenario.q0, dtype=float)
    q[0] = 2.0 * np.arctan2(target[1], target[0]) - scenario.q0[0]
    lo, hi = bounds.of(0)
    for _ in range(5):
        q = q + bounded_step(robot.position_jacobian(q), target - robot.position(q), q, lo, hi)
    if np.linalg.norm(robot.position(q) - target) > 1e-9 or (q < lo).any() or (q > hi).any():
        raise RuntimeError(f"the mirrored start {q} misses the start point or a bound")
    return q


def paper_cases() -> Iterator[tuple[str, Scenario, tuple[int, ...]]]:
    """(case, scenario, orders) of a-c: the built-in and its three variations."""
    scenario = predik.get_builtin("paper-planar4")
    yield "a. paper-planar4", scenario, (2, 1, 3)
    for acceleration in (0.3, 1.0):
        reference = predik.CartesianReference(
            predik.Circle([0.0, 2.0], 1.0), predik.Trapezoidal(3.0, acceleration)
        )
        task = predik.PositionTask(scenario.robot, reference)
        yield (
            f"b. acceleration phase {acceleration} s",
            dataclasses.replace(scenario, task=task),
            (2, 1, 3),
        )
    q0 = mirrored_start(scenario)
    yield (
        f"c. other branch, q0 = {np.array2string(q0, precision=4)}",
        dataclasses.replace(scenario, q0=q0),
        (2, 1, 3),
    )


def robot_cases() -> Iterator[tuple[str, Scenario, tuple[int, ...]]]:
    """(case, scenario, orders) of d: the URDF built-ins (their default tail replaced)."""
    panda = predik.get_builtin("panda-circle")
    table1 = predik.TimeGrid.table1(1e-3)
    four_steps = predik.TimeGrid.four_step(1e-3)
    # Joint 4 comes within 0.083 rad of its lower limit on the circle: raised by 0.12 rad, the
    # limit is in the way and the joint must rest on it while the others draw the circle.
    lower = panda.bounds.position_min.copy()
    lower[3] = -2.95
    narrow = dataclasses.replace(
        panda, bounds=dataclasses.replace(panda.bounds, position_min=lower)
    )
    yield "d. panda-circle, Table 1 grid", with_grid(panda, table1), (2, 3)
    yield "d. panda-circle, 4-step grid", with_grid(panda, four_steps), (2, 3)
    yield "d. panda-circle q4 ≥ -2.95, Table 1 grid", with_grid(narrow, table1), (2, 3)
    yield "d. panda-circle q4 ≥ -2.95, 4-step grid", with_grid(narrow, four_steps), (2, 3)
    yield "d. ur5-line, Table 1 grid", with_grid(predik.get_builtin("ur5-line"), table1), (2, 3)


def levels_text(levels: dict[str, int]) -> str:
    """The levels that occurred, e.g. ``nominal 2282, soft_tail 718``."""
    return ", ".join(f"{name} {count}" for name, count in levels.items() if count)


def measure(scenario: Scenario, order: int, duration: float | None) -> dict[str, Any]:
    """One closed-loop run of the predictive controller: the table's columns."""
    controller = scenario.make_controller("predictive", order)
    if duration is not None:
        duration = min(duration, scenario.task.duration)
    m = predik.simulate(controller, scenario.initial_state(order), duration).metrics
    return {
        "levels": levels_text(m["levels"]),
        "violation": "/".join(f"{value:.1e}" for value in m["violation"].values()),
        "task error": f"{m['task_error_max']:.2e}",
        "delay": f"{round(m['time_scaling']['final_delay_s'], 3) + 0.0:.3f}",  # no "-0.000"
        "peak |q̈|": f"{m['peak']['acceleration']:.2f}",
        "control RMS": f"{m['control_rms']:.3f}",
        "median cycle": f"{1e6 * m['cycle_time_s']['median']:.0f}",
    }


TABLE_HEADER = (
    "| case | k | tail | primal_tol | levels | "
    "violation q/q̇/q̈(/q⃛ where jerk-bounded) [rad, /s, /s², /s³] | "
    "task error max [m] | task delay [s] | peak abs q̈ [rad/s²] | control RMS | "
    "median cycle [µs] |"
)


def table_rows(
    cases: Iterator[tuple[str, Scenario, tuple[int, ...]]], duration: float | None
) -> Iterator[str]:
    """Markdown rows: every case, order, tail and tolerance (printed as they come)."""
    for case, scenario, orders in cases:
        for order in orders:
            for tail in ("zero", "viable"):
                for tolerance, settings in TOLERANCES:
                    row = measure(with_tail(scenario, tail, settings), order, duration)
                    line = f"| {case} | {order} | {tail} | {tolerance} | " + " | ".join(
                        row.values()
                    )
                    print(line + " |", flush=True)
                    yield line + " |"


# --- the joint-limit demonstration -----------------------------------------------------------


def joint_limit_scenario(
    grid: predik.TimeGrid | None = None, settings: dict[str, float] | None = None
) -> Scenario:
    """A 3-link planar arm (unit links) drawing a line that pulls joint 1 onto its upper limit.

    Joint 1 ∈ [−0.5, 0.5] rad, joints 2-3 ∈ [−2.5, 2.5] rad, |q̇| ≤ 2 rad/s, |q̈| ≤ 20 rad/s²;
    the hand goes in 3 s (trapezoidal speed, 0.5 s acceleration phase) from where
    :data:`LIMIT_Q0` puts it to where :data:`LIMIT_END` does, which joint 1 alone would reach
    by turning 0.8 rad; q̄ = q0. k = 2, 1 kHz, λ = 5·10⁻³.

    Args:
        grid: The predictive grid; default Table 1's with the viable tail.
        settings: DAQP settings; default predik's.
    """
    robot = predik.PlanarArm([1.0, 1.0, 1.0])
    bounds = predik.JointBounds.symmetric(
        [-0.5, -2.5, -2.5], [LIMIT_UPPER, 2.5, 2.5], velocity=2.0, acceleration=20.0
    )
    q0 = np.array(LIMIT_Q0)
    line = predik.Line(robot.position(q0), robot.position(np.array(LIMIT_END)))
    task = predik.PositionTask(
        robot, predik.CartesianReference(line, predik.Trapezoidal(LIMIT_TASK, 0.5))
    )
    task.check_workspace()
    settings = {} if settings is None else dict(settings)
    tuning = Tuning(
        sample_time=1e-3, input_weight=5e-3, range_reference=q0, solver_settings=settings
    )
    grid = predik.TimeGrid.table1(1e-3, tail="viable") if grid is None else grid
    return Scenario(
        name="joint-limit",
        description="3-link arm, a line that pulls joint 1 onto its upper limit",
        robot=robot,
        task=task,
        bounds=bounds,
        q0=q0,
        tuning=tuning,
        predictive=predik.PredictiveConfig.from_tuning(tuning, order=2, grid=grid),
    )


def limit_oscillation(
    result: predik.RunResult, joint: int = 0, upper: float = LIMIT_UPPER
) -> dict[str, float]:
    """How a joint meets its upper limit: overshoot, ringing and the gap it rests at.

    Returns:
        ``overshoot`` [rad]: largest excess beyond the limit (0: none); ``reversals <band>``:
        sign changes of q̇ while within each of :data:`BANDS` of the limit, at speeds above
        :data:`STILL`; ``arrival`` [s]: first time within the widest band (NaN: never);
        ``final_gap`` [rad]: limit minus q at the end; ``rest_speed`` [rad/s] and
        ``rest_acceleration`` [rad/s²]: largest |q̇| and |q̈| over the last 0.5 s (the line is
        done: the joint should be still).
    """
    profiles = joint_profiles(result.log)
    q, v = profiles[0][:-1, joint], profiles[1][:-1, joint]
    a = profiles[2][: q.size, joint]  # k = 3 logs q̈ at every sample, k = 2 per interval
    time = result.log.time[: q.size]
    gap = upper - q
    last = time >= time[-1] - 0.5
    measures: dict[str, float] = {"overshoot": float(max(0.0, -gap.min()))}
    for band in BANDS:
        moving = np.sign(v[(gap <= band) & (np.abs(v) > STILL)])
        measures[f"reversals {band:g}"] = int(np.count_nonzero(np.diff(moving)))
    near = gap <= max(BANDS)
    return {
        **measures,
        "arrival": float(time[np.argmax(near)]) if near.any() else float("nan"),
        "final_gap": float(gap[-1]),
        "rest_speed": float(np.abs(v[last]).max()),
        "rest_acceleration": float(np.abs(a[last]).max()),
    }


def joint_limit_runs(
    duration: float | None,
) -> list[tuple[str, predik.RunResult, Scenario, bool]]:
    """(label, result, scenario, drawn) of the demonstration's controllers (k = 2, and the
    viable tail at k = 3 too)."""
    viable = predik.TimeGrid.table1(1e-3, tail="viable")
    four_steps = predik.TimeGrid.growing(1e-3, 4, 8.0, tail="viable")
    runs: list[tuple[str, Scenario, str, bool, int]] = [
        ("local QP", joint_limit_scenario(), "local-qp", True, 2),
        ("predictive, viable tail, Table 1", joint_limit_scenario(viable), "predictive", True, 2),
        (
            "predictive, viable tail, 4-step grid",
            joint_limit_scenario(four_steps),
            "predictive",
            True,
            2,
        ),
        (
            "predictive, zero tail, Table 1",
            joint_limit_scenario(predik.TimeGrid.table1(1e-3)),
            "predictive",
            True,
            2,
        ),
        (
            "predictive, viable tail, Table 1, DAQP's primal_tol 1e-6",
            joint_limit_scenario(viable, LOOSE),
            "predictive",
            False,
            2,
        ),
        (
            "k = 3 predictive, viable tail, Table 1",
            joint_limit_scenario(viable),
            "predictive",
            False,
            3,
        ),
        (
            "k = 3 predictive, viable tail, 4-step grid",
            joint_limit_scenario(four_steps),
            "predictive",
            False,
            3,
        ),
        (
            "k = 3 predictive, zero tail, Table 1",
            joint_limit_scenario(predik.TimeGrid.table1(1e-3)),
            "predictive",
            False,
            3,
        ),
    ]
    out = []
    for label, scenario, kind, drawn, order in runs:
        result = predik.simulate(
            scenario.make_controller(kind, order),
            scenario.initial_state(order),
            LIMIT_RUN if duration is None else min(duration, LIMIT_RUN),
        )
        out.append((label, result, scenario, drawn))
    return out


def joint_limit_figure(runs: list[tuple[str, predik.RunResult, Scenario, bool]]) -> Any:
    """Joint 1's q, distance to the limit (symlog), q̇ and q̈ against time, bounds dashed."""
    figure = new_figure((9.0, 10.0))
    axes = figure.subplots(4, 1, sharex=True)
    styles = ("tab:red", "tab:blue", "tab:green", "tab:orange")
    bounds = runs[0][2].bounds
    drawn = [run for run in runs if run[3]]
    for (label, result, _, _), color in zip(drawn, styles, strict=True):
        profiles = joint_profiles(result.log)
        time = result.log.time
        q, v, a = profiles[0][:, 0], profiles[1][:, 0], profiles[2][:, 0]
        axes[0].plot(time, q, color=color, lw=1.1, label=label)
        axes[1].plot(time, LIMIT_UPPER - q, color=color, lw=1.1)
        axes[2].plot(time, v, color=color, lw=1.1)
        axes[3].plot(time[: a.size], a, color=color, lw=0.8)
    for ax, d in ((axes[0], 0), (axes[2], 1), (axes[3], 2)):
        lo, hi = bounds.of(d)
        for bound in (lo[0], hi[0]):
            ax.axhline(bound, color="0.4", ls="--", lw=0.9)
    axes[1].axhline(0.0, color="0.4", ls="--", lw=0.9)
    axes[1].set_yscale("symlog", linthresh=1e-6)
    axes[0].set_ylabel("q1 [rad]")
    axes[1].set_ylabel("q1,max − q1 [rad]")
    axes[2].set_ylabel("q̇1 [rad/s]")
    axes[3].set_ylabel("q̈1 [rad/s²]")
    axes[2].set_ylim(-0.5, 0.5)  # the velocity bounds ±2 rad/s would flatten the ringing
    axes[3].set_ylim(-21.0, 21.0)
    axes[-1].set_xlabel("time [s]")
    axes[0].legend(loc="lower right", fontsize=8)
    axes[0].set_title("joint 1 driven onto its upper limit (3-link arm, k = 2; dashed: bounds)")
    for ax in axes:
        ax.grid(alpha=0.3)
    figure.tight_layout()
    return figure


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="the viable tail against the zero tail")
    parser.add_argument("out", nargs="?", default="viable-tail", help="output folder")
    parser.add_argument("--duration", type=float, default=None, help="cut every run [s]")
    args = parser.parse_args(argv)
    out, duration = Path(args.out), args.duration
    lines = ["# The viable tail against the zero tail", "", TABLE_HEADER]
    lines.append("|---" * TABLE_HEADER.count(" | ") + "|---|")
    print(TABLE_HEADER)
    lines += list(table_rows(paper_cases(), duration))
    if find_spec("pinocchio") is not None:
        lines += list(table_rows(robot_cases(), duration))
    else:
        print("panda-circle, ur5-line: skipped (needs the [robots] extra)")
    reversals = " | ".join(f"q̇ reversals within {band * 1e3:g} mrad" for band in BANDS)
    header = (
        "| controller | levels | violation q [rad] | task error max [m] | "
        f"overshoot [rad] | {reversals} | arrival [s] | final gap [rad] | "
        "rest abs q̇ [rad/s] | rest abs q̈ [rad/s²] |"
    )
    lines += ["", "## Joint 1 driven onto its limit", "", header]
    lines.append("|---" * header.count(" | ") + "|---|")
    print(header)
    runs = joint_limit_runs(duration)
    for label, result, _, _ in runs:
        o = limit_oscillation(result)
        m = result.metrics
        counts = " | ".join(str(o[f"reversals {band:g}"]) for band in BANDS)
        line = (
            f"| {label} | {levels_text(m['levels'])} | {m['violation']['position']:.1e} | "
            f"{m['task_error_max']:.2e} | {o['overshoot']:.1e} | {counts} | {o['arrival']:.3f} | "
            f"{o['final_gap']:.1e} | {o['rest_speed']:.1e} | {o['rest_acceleration']:.1e} |"
        )
        print(line)
        lines.append(line)
    out.mkdir(parents=True, exist_ok=True)
    (out / "viable_tail.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    written = save_figures([("joint_limit.png", joint_limit_figure(runs))], out)
    print(f"written {out / 'viable_tail.md'} and {written[0]}")


if __name__ == "__main__":
    main()
