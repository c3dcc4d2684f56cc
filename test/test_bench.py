"""The benchmarks measure what they say (bench/): their probes are answered by the suite's own
nodes. Speeds are not asserted here (bench/run.py prints them); that each probe state gets its
answer is, so that a change to what the nodes accept cannot leave a benchmark row empty."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

import bench_ros  # noqa: E402


def test_the_latency_probe_states_are_answered_by_the_suite_controller_and_the_bare_one():
    """The probe publishes the plant's own samples (flight.plant, nodes.plant.fill_state): the
    controller accepts them (a probe state without the 'orbital' frame, or stamped with the
    wall clock, is refused and the row came out 'no answers')."""
    runs = bench_ros.latency_runs(rate_hz=50.0, duration_s=2.0, rounds=1)
    for kind in ("suite", "bare"):
        (run,) = runs[kind]
        sent = len(run["intervals"]) + 1
        assert len(run["latencies"]) >= 0.9 * sent, (kind, len(run["latencies"]), sent)
