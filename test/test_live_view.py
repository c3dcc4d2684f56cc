"""--foxglove: the live view (nodes/live_view.py) over the Foxglove WebSocket protocol, read by a
real WebSocket client (the `websockets` package) from a real mission, on the short mission
(0.5 Hz control, 60 -> 65 deg, about 1,575 steps)."""

import json
import math
import queue
import re
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from websockets.sync.client import connect

from tether_deployer import cli
from tether_deployer.bag.types import definition
from tether_deployer.core.config import MissionConfig
from tether_deployer.nodes.record_topics import suite_topics
from tether_deployer.nodes.topics import LOCKSTEP
from tether_deployer_msgs.msg import TetherState

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"model": "full", "control_rate_hz": 0.5, "initial_amplitude_deg": 60.0,
         "target_amplitude_deg": 65.0}
# The SDK answers foxglove.sdk.v1 (foxglove.websocket.v1 renamed); Foxglove offers both.
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
MESSAGE_DATA = 0x01  # the protocol's binary opcode: u8 op, u32 subscription id, u64 log time


def _config(tmp_path, **more) -> str:
    import yaml

    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": {**SHORT, **more}}}))
    return str(path)


def _lines(stream, out: queue.Queue) -> None:
    for line in stream:
        out.put(line)


def _recv_json(ws) -> dict:
    while True:
        frame = ws.recv(timeout=10)
        if isinstance(frame, str):
            return json.loads(frame)


def _watch(argv: list[str], topics: tuple[str, ...], count: int):
    """Run `tether-deployer ARGV --foxglove 0 --json` in a subprocess, connect to the URL it
    prints on stderr, check serverInfo, subscribe to topics and collect count messageData
    frames of each as (log time ns, CDR bytes). Returns (URL, port, the advertised channels by
    topic, {topic: frames}, the --json summary)."""
    proc = subprocess.Popen([sys.executable, "-m", "tether_deployer", *argv, "--json",
                             "--foxglove", "0"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    err: queue.Queue = queue.Queue()
    threading.Thread(target=_lines, args=(proc.stderr, err), daemon=True).start()
    try:
        url = None
        deadline = time.monotonic() + 60.0
        while url is None:
            try:
                line = err.get(timeout=1)
            except queue.Empty:
                assert time.monotonic() < deadline and proc.poll() is None, "no live view URL"
                continue
            got = re.search(r"live view on (ws://127\.0\.0\.1:(\d+))", line)
            url = got and got.group(1)
        frames: dict[str, list] = {t: [] for t in topics}
        with connect(url, subprotocols=SUBPROTOCOLS, proxy=None, open_timeout=10) as ws:
            assert ws.subprotocol in SUBPROTOCOLS
            info = _recv_json(ws)
            assert info["op"] == "serverInfo" and "time" in info["capabilities"]
            advertised = _recv_json(ws)
            assert advertised["op"] == "advertise"
            channels = {c["topic"]: c for c in advertised["channels"]}
            ids = dict(enumerate(topics, start=7))
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": i, "channelId": channels[t]["id"]} for i, t in ids.items()]}))
            while min(len(f) for f in frames.values()) < count:
                frame = ws.recv(timeout=10)
                if isinstance(frame, bytes) and frame[0] == MESSAGE_DATA:
                    sub_id, log_ns = struct.unpack_from("<IQ", frame, 1)
                    frames[ids[sub_id]].append((log_ns, frame[13:]))
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0
    summary = json.loads(out)
    live = summary["live_view"]
    assert live["port"] == int(got.group(2)) and live["url"] == url and live["error"] is None
    return channels, frames, summary


def _stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_mission_serves_tether_state_to_a_websocket_client(tmp_path):
    """A realtime mission (1000x: about 3 s of wall time) with --foxglove 0: the URL on stderr,
    serverInfo and the advertised channels (every suite topic, CDR with its ros2msg schema), a
    subscription to tether/state whose messageData frames decode (rclpy) to sane states
    logged at their simulated stamps, and the port in the --json summary."""
    cfg = MissionConfig(**SHORT)
    channels, frames, summary = _watch(
        ["mission", "--config", _config(tmp_path, time_mode="realtime", speedup=1000.0)],
        ("/tether/state",), 20)
    assert set(channels) == {"/" + t[0].lstrip("/") for t in suite_topics(LOCKSTEP)}
    state = channels["/tether/state"]
    assert (state["encoding"], state["schemaEncoding"], state["schemaName"]) == (
        "cdr", "ros2msg", "tether_deployer_msgs/msg/TetherState")
    assert state["schema"] == definition("tether_deployer_msgs/msg/TetherState")[0]
    states = [(t, deserialize_message(data, TetherState)) for t, data in frames["/tether/state"]]
    for log_ns, msg in states:
        assert math.isfinite(msg.alpha_rad) and abs(msg.alpha_rad) < math.pi / 2
        assert cfg.reel_length_min_m <= msg.reel_length_m <= cfg.reel_length_max_m
        assert 0.0 < msg.length_m <= cfg.reel_length_max_m and msg.tension_n >= 0.0
        assert log_ns == _stamp_ns(msg)  # simulated time: the step k at k * dt
        assert _stamp_ns(msg) == round(msg.step / cfg.control_rate_hz * 1e9)
    steps = [m.step for _t, m in states]
    assert steps == sorted(steps) and len(set(steps)) == len(steps)
    assert summary["status"] == "released"
    live = summary["live_view"]
    assert live["logged"] >= len(states) and live["received"]["/tether/state"] >= len(states)
    # nobody watched the others: not subscribed, nothing taken; /clock (the time) always
    assert set(live["received"]) == {"/tether/state", "/clock"}


def test_hil_serves_the_reel_joint_too():
    """hil --foxglove: the view on the run's domain also serves the driver's /joint_states,
    logged at the sample's stamp (simulated time)."""
    _channels, frames, summary = _watch(["hil", "--set", "control_rate_hz=0.5", "--set",
                                         "initial_amplitude_deg=60", "--set",
                                         "target_amplitude_deg=65", "--set", "model=full"],
                                        ("/joint_states", "/tether/state"), 5)
    for log_ns, data in frames["/joint_states"]:
        sample = deserialize_message(data, JointState)
        assert sample.name == ["reel_joint"] and math.isfinite(sample.position[0])
        assert log_ns == _stamp_ns(sample)
    assert summary["status"] == "released"
    assert summary["live_view"]["received"]["/joint_states"] >= 5


def test_a_lockstep_mission_with_the_live_view_releases_as_without_it(tmp_path, capfd):
    """The view only reads: the lockstep mission's release is the same, bit for bit; with no
    client it took nothing but /clock (the time; a lockstep mission may end before the view's
    /clock subscription has matched, so /clock may be missing too)."""
    config = _config(tmp_path)
    runs = []
    for extra in ([], ["--foxglove", "0"]):
        assert cli.main(["mission", "--json", "--config", config, *extra]) == 0
        runs.append(json.loads(capfd.readouterr().out))
    plain, viewed = runs
    assert "live_view" not in plain
    assert viewed["release"] == plain["release"] and viewed["status"] == "released"
    assert viewed["control_steps"] == plain["control_steps"]
    # no ROS_DOMAIN_ID (conftest): both picked a free domain (the view's said "argument")
    assert viewed["domain_source"] == plain["domain_source"] == "picked"
    received = viewed["live_view"]["received"]
    assert set(received) <= {"/clock"} and viewed["live_view"]["logged"] == 0


def _one_line(capfd, argv) -> str:
    code = cli.main(list(argv))
    _out, err = capfd.readouterr()
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.mark.parametrize("command", ["mission", "hil"])
@pytest.mark.parametrize("port", ["abc", "-1", "65536", "1.5", ""])
def test_a_bad_port_is_one_line(capfd, command, port):
    with pytest.raises(SystemExit) as stop:
        cli.main([command, "--foxglove", port])
    assert stop.value.code == 2
    _out, err = capfd.readouterr()
    assert len(err.strip().splitlines()) == 1 and "--foxglove" in err
    assert "TCP port 0..65535" in err


@pytest.fixture
def no_runs(monkeypatch):
    """Nothing may be flown: the port is refused before the mission's nodes exist."""
    def ran(*_a, **_k):
        pytest.fail("the command started its mission before refusing the port")

    from tether_deployer import hil
    from tether_deployer.nodes import runner

    monkeypatch.setattr(runner, "run_mission", ran)
    monkeypatch.setattr(hil.subprocess, "Popen", ran)


@pytest.mark.parametrize("command", ["mission", "hil"])
def test_a_port_in_use_is_one_line_before_the_mission(capfd, no_runs, command):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        line = _one_line(capfd, [command, "--foxglove", str(port)])
    assert line.startswith(f"tether-deployer: error: --foxglove {port}: cannot serve on "
                           f"127.0.0.1:{port}")
    assert "in use" in line
