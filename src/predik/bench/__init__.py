"""Timing benchmarks of predik: ``predik bench``, ``python -m predik.bench``.

Shipped inside the package, so that ``predik bench`` works from any installation (the
``benchmarks/`` folder of a source checkout only forwards here, for ``python -m benchmarks``):

- :mod:`~predik.bench.cycle`: whole control cycles of a scenario in closed loop, keeping copies
  of some cycles' QPs;
- :mod:`~predik.bench.solvers`: those QPs solved by DAQP and by the optional backends;
- :mod:`~predik.bench.scaling`: cycle time against joints, prediction and control instants;
- :mod:`~predik.bench.ladder`: the fallback levels' cycles on a 7-joint arm (the Panda);
- :mod:`~predik.bench.runner`: all of them, the printed tables, ``bench.json`` and the plot;
- :mod:`~predik.bench.instructions`: instructions per cycle under callgrind.
"""
