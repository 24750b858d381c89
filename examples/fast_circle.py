"""The paper's circle far too fast: task scaling slows the progress, keeps the path and bounds.

Usage: python examples/fast_circle.py [OUT_DIR]   (writes OUT_DIR/time_scaling.png)
"""

import dataclasses
import sys
from pathlib import Path

import predik
from predik.plots.timeseries import time_scaling_figure

out = Path(sys.argv[1] if len(sys.argv) > 1 else "fast-circle")
scenario = predik.get_builtin("paper-planar4")
runs = []
for duration, order in ((1.0, 1), (1.0, 2), (0.5, 2)):
    reference = predik.CartesianReference(
        predik.Circle([0.0, 2.0], 1.0), predik.Trapezoidal(duration, duration / 6)
    )
    task = predik.PositionTask(scenario.robot, reference)
    config = dataclasses.replace(scenario.predictive, order=order)
    controller = predik.PredictiveController(task, scenario.bounds, config)
    result = predik.simulate(controller, scenario.initial_state(order), duration=3 * duration)
    m = result.metrics
    print(
        f"circle in {duration} s, k = {order}: min rate {m['time_scaling']['min']:.3f}, "
        f"delay {m['time_scaling']['final_delay_s']:.3f} s, task error max "
        f"{m['task_error_max']:.2e} m, violations {m['violation']}, levels {m['levels']}"
    )
    runs.append((f"circle in {duration} s, k = {order}", result, task))

out.mkdir(parents=True, exist_ok=True)
figure, _ = time_scaling_figure(runs, "the paper's circle 3x and 6x too fast (task scaling)")
figure.savefig(out / "time_scaling.png", dpi=120)
print(f"written {out / 'time_scaling.png'}")
