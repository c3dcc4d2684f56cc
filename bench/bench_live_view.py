"""The live view's cost: a lockstep mission with and without --foxglove, interleaved.

    .venv/bin/python bench/bench_live_view.py [--rate-hz 10] [--rounds 8]

Runs `tether-deployer mission --json` on the short mission (full model, 60 -> 65 deg) at
--rate-hz in a subprocess four ways, round after round: without the view; with --foxglove 0 and
no client; with a WebSocket client (in this process) subscribed to /tether/state; with one
subscribed to every channel. Prints each run's mission wall time (the summary's wall_time_s),
the process CPU (user + system, start-up included) and the messages forwarded, then the
medians. A client run whose client saw nothing (it connected too late) is not counted. The
numbers in docs/hil.md ("Foxglove") come from `--rounds 8`.
"""

from __future__ import annotations

import argparse
import json
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import yaml
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SHORT = {"model": "full", "initial_amplitude_deg": 60.0, "target_amplitude_deg": 65.0}
MODES = (("mission", False, None), ("--foxglove, no client", True, None),
         ("--foxglove, client on /tether/state", True, "/tether/state"),
         ("--foxglove, client on every channel", True, "all"))


def _client(url: str, watch: str, frames: list) -> None:
    try:
        _watch(url, watch, frames)
    except ConnectionClosed:  # the mission ended
        pass


def _watch(url: str, watch: str, frames: list) -> None:
    with connect(url, subprotocols=["foxglove.sdk.v1"], proxy=None) as ws:
        advertised = None
        while advertised is None or advertised.get("op") != "advertise":
            frame = ws.recv()
            if isinstance(frame, str):
                advertised = json.loads(frame)
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": c["id"], "channelId": c["id"]} for c in advertised["channels"]
            if watch == "all" or c["topic"] == watch]}))
        while True:
            frame = ws.recv()
            if isinstance(frame, bytes) and frame[0] == 1:
                frames[0] += 1


def run(config: str, view: bool, watch: str | None) -> dict:
    proc = subprocess.Popen(
        [sys.executable, "-m", "tether_deployer", "mission", "--json", "--config", config]
        + (["--foxglove", "0"] if view else []),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    frames = [0]

    def read_stderr():
        for line in proc.stderr:
            found = re.search(r"live view on (ws://\S+)", line)
            if found and watch:
                threading.Thread(target=_client, args=(found.group(1), watch, frames),
                                 daemon=True).start()

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = proc.stdout.read()
    proc.wait()
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    reader.join(timeout=5)
    summary = json.loads(out)
    return {"wall_s": summary["wall_time_s"], "steps": summary["control_steps"],
            "cpu_s": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
            "forwarded": summary.get("live_view", {}).get("logged", 0), "client_frames": frames[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate-hz", type=float, default=10.0)
    parser.add_argument("--rounds", type=int, default=8)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "short.yaml"
        config.write_text(yaml.safe_dump({"/**": {"ros__parameters": {
            **SHORT, "control_rate_hz": args.rate_hz}}}))
        results = {name: [] for name, _v, _w in MODES}
        for r in range(args.rounds):
            for name, view, watch in MODES:
                got = run(str(config), view, watch)
                counted = not watch or got["client_frames"] > 0
                print(f"round {r} {name:38s} wall {got['wall_s']:7.3f} s  cpu "
                      f"{got['cpu_s']:6.2f} s  steps {got['steps']}  forwarded "
                      f"{got['forwarded']}" + ("" if counted else "  (client saw nothing)"),
                      flush=True)
                if counted:
                    results[name].append(got)
    for name, runs in results.items():
        if runs:
            print(f"{name:38s} median wall {statistics.median(g['wall_s'] for g in runs):.2f} s, "
                  f"cpu {statistics.median(g['cpu_s'] for g in runs):.2f} s, forwarded "
                  f"{statistics.median(g['forwarded'] for g in runs):.0f} ({len(runs)} runs)")


if __name__ == "__main__":
    main()
