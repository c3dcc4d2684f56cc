"""The recorder's bulk take (nodes.raw_take.RawQueue) against rclpy's public raw subscription.

    .venv/bin/python bench/bench_raw_take.py [--rate-hz 1] [--rounds 2]

Runs the default mission at --rate-hz through the three nodes without a recorder, with the
recorder as it is (RawQueue: bulk takes from an unspun node), and with the recorder's
subscriptions replaced by rclpy's public raw subscriptions (`create_subscription(..., raw=True)`
with a callback, spun by the mission's executor), interleaved, each on its own DDS domain
(200..230); prints the wall times and medians. Each recorded run is checked to hold every
published state.
"""

from __future__ import annotations

import argparse
import random
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import tether_deployer.nodes.recorder as recorder
from tether_deployer.core.config import MissionConfig
from tether_deployer.nodes.recorded_mission import run_recorded_mission
from tether_deployer.nodes.runner import run_mission

_BULK_INIT = recorder.RecorderNode.__init__


class _Callbacks:
    """What _drain takes from: the messages the callbacks appended."""

    def __init__(self, sub, items):
        self.sub, self.items = sub, items

    def take_all(self, append, _conn, _now) -> None:
        for item in self.items:
            append(item)
        self.items.clear()


def _callback_init(self, **kwargs):
    _BULK_INIT(self, **kwargs)
    swapped = []
    for queue, conn in self._queues:
        sub = queue.sub
        name, cls, qos = sub.topic_name, sub.msg_type, sub.qos_profile
        self._inner.destroy_subscription(sub)
        items: list = []

        def on_message(data, conn=conn, append=items.append, now=time.time_ns):
            append((conn, now(), data))

        swapped.append((_Callbacks(self.create_subscription(cls, name, on_message, qos,
                                                            raw=True), items), conn))
    self._queues = swapped


def _run(variant: str, cfg: MissionConfig, bag: Path) -> float:
    domain = random.randint(200, 230)
    if variant == "none":
        return run_mission(cfg, domain_id=domain)["wall_time_s"]
    recorder.RecorderNode.__init__ = _callback_init if variant == "callbacks" else _BULK_INIT
    try:
        shutil.rmtree(bag, ignore_errors=True)
        s = run_recorded_mission(cfg, bag, "mcap", domain_id=domain)
    finally:
        recorder.RecorderNode.__init__ = _BULK_INIT
    expected = s["messages_by_topic"]["state"] + s["state_resends"]
    assert s["recorded"]["/tether/state"] == expected, f"{variant}: a state was not recorded"
    return s["wall_time_s"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate-hz", type=float, default=1.0)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    cfg = MissionConfig(control_rate_hz=args.rate_hz)
    times: dict[str, list[float]] = {"none": [], "RawQueue": [], "callbacks": []}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.rounds):
            for variant, runs in times.items():
                runs.append(_run(variant, cfg, Path(tmp) / "bag"))
    base = statistics.median(times["none"])
    for variant, runs in times.items():
        median = statistics.median(runs)
        print(f"{variant:10s} [s]: " + ", ".join(f"{x:.2f}" for x in runs)
              + f"; median {median:.2f} (+{100 * (median / base - 1):.1f} %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
