"""Quick start: the paper's planar arm drawing its circle with the predictive controller."""

import numpy as np

import predik

scenario = predik.get_builtin("paper-planar4")  # Section 4, Tables 1 and 2
controller = scenario.make_controller("predictive", order=2)  # acceleration level, k = 2
result = predik.simulate(controller, scenario.initial_state(order=2))

m = result.metrics
print(f"task error max {m['task_error_max']:.2e} m, peak |q̇| {m['peak']['velocity']:.2f} rad/s")
print(
    f"peak |q̈| {m['peak']['acceleration']:.1f} rad/s², cycles with relaxed tail bounds "
    f"{m['fallback_cycles']}"
)
assert np.all(result.log.command <= 100.0 + 1e-12)  # accelerations within Table 2
