"""The paper's comparison (Section 4, Figures 1-4) in a few lines.

Runs the predictive controller and the local QP at k = 1 and k = 2 and the pseudo-inverse on
the built-in ``paper-planar4``, prints the measured claims and writes the metrics and figures
into ``compare-paper/`` (or the folder given as the first argument). The same as
``predik compare paper-planar4 --out compare-paper``.
"""

from __future__ import annotations

import sys

from predik.comparison import compare, paper_claims


def main(out: str = "compare-paper") -> None:
    metrics = compare("paper-planar4", out)
    for m in metrics:
        print(
            f"{m['controller']:>10s} k={m['order']}: task error max {m['task_error_max']:.2e} m, "
            f"peak |q̈| {m['peak']['acceleration']:7.1f} rad/s², control rms {m['control_rms']:.3g}"
        )
    for name, value in paper_claims(metrics).items():
        print(f"{name}: {value:.3g}")
    print(f"metrics and figures written to {out}/")


if __name__ == "__main__":
    main(*sys.argv[1:2])
