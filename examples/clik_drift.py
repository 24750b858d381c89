"""Task drift of the linearised constraint (33) with and without the CLIK feedback."""

import dataclasses

import predik

scenario = predik.get_builtin("paper-planar4")
print("| k | CLIK gain K | task error max [m] | task error RMS [m] |")
print("|---|---|---|---|")
for order in (1, 2):
    for gain in (0.0, 100.0):
        config = dataclasses.replace(scenario.predictive, order=order, clik_gain=gain)
        controller = predik.PredictiveController(scenario.task, scenario.bounds, config)
        metrics = predik.simulate(controller, scenario.initial_state(order)).metrics
        print(
            f"| {order} | {gain:g} | {metrics['task_error_max']:.2e} | "
            f"{metrics['task_error_rms']:.2e} |"
        )
