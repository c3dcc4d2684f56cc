"""The one percentile rule of the repository: numpy's percentile, method "linear" (numpy's
default, Hyndman and Fan's type 7: interpolated between the two nearest order statistics at
rank q/100 (n - 1)). Used by the Monte Carlo summary, the reel driver's latencies (and so the
HIL report) and the benchmarks (bench/bench_ros.py, bench/bench_hil.py)."""

from __future__ import annotations

import numpy as np

METHOD = "linear"


def percentile(values, q):
    """The q-th percentile(s) of values, q in [0, 100] (a number or a sequence of them: a float
    or a numpy array). values must not be empty."""
    return np.percentile(np.asarray(values, dtype=float), q, method=METHOD)
