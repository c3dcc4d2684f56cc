"""What goes into a bag: every topic of the suite (one table), and the mission's own record.

- nodes.topics.SUITE_TOPICS names every topic every node of the suite publishes, with its type
  and QoS (checked against the ROS graph of real nodes), so the recorder cannot forget one;
- `mission --bag` with config/sensors.yaml (shortened) and `hil --bag` (short lockstep) store
  every message of every topic their nodes published (read back with rosbags and `mcap`);
- the mission's config travels in the bag: after rosbags-convert (mcap -> sqlite3 -> mcap),
  which drops metadata.yaml's custom_data, `report` gives the same summary;
- --topics / --exclude choose topics of the table; a bad name is one line and exit status 2;
- the recorder's bulk take (RawQueue, rclpy's subscription handle) is pinned to the rclpy it
  was checked with.
"""

import json
import os
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

import pytest
import yaml
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from std_msgs.msg import String

from tether_deployer import cli
from tether_deployer.bag import Bag, CrashSafeWriter
from tether_deployer.bag.mission import report
from tether_deployer.bag.record import (
    CONFIG_KEY,
    CONFIG_TOPIC,
    MCAP_METADATA_NAME,
    custom_data,
    mission_record,
)
from tether_deployer.core import config
from tether_deployer.hil import run_hil
from tether_deployer.nodes.controller import ControllerNode
from tether_deployer.nodes.estimator import EstimatorNode
from tether_deployer.nodes.params import mission_overrides
from tether_deployer.nodes.plant import PLANT_KEYS, PlantNode
from tether_deployer.nodes.raw_take import RawQueue
from tether_deployer.nodes.recorded_mission import run_recorded_mission
from tether_deployer.nodes.reel_driver import ReelDriverNode
from tether_deployer.nodes.release_logic import ReleaseLogicNode
from tether_deployer.nodes.topics import (
    LOCKSTEP,
    STATE_QOS,
    STATE_TOPIC,
    TIME_MODES,
    absolute,
    suite_topics,
)
from tether_deployer_msgs.msg import TetherState

ROOT = Path(__file__).resolve().parents[1]
# rcl's own topics of every node (and a lifecycle node's), not the suite's
ROS_OWN = ("/rosout", "/parameter_events")
RC = "reel_velocity_controller"
# config/sensors.yaml at 0.5 Hz for half an orbit: ~1,350 states, ~5,600 sensor readings
SENSORS = config.load(ROOT / "config" / "sensors.yaml").replace(control_rate_hz=0.5,
                                                                 time_limit_orbits=0.5)
# the versions of rclpy RawQueue (nodes/raw_take.py) was checked with: on another rclpy, check
# that Subscription.handle.take_message(msg_type, raw=True) still returns (bytes, info with
# 'received_timestamp') or None, then add the version here
RCLPY_CHECKED = {"7.1.5", "7.1.6"}


def _counts(path) -> dict:
    with Bag(path) as bag:
        return {name: n for name, (_type, n) in bag.topics.items()}


def _mcap_counts(path) -> dict:
    """Messages per topic as the `mcap` library (an independent reader) reads the file."""
    from mcap.reader import make_reader

    counts = {}
    with open(next(Path(path).glob("*.mcap")), "rb") as f:
        reader = make_reader(f)
        for channel in reader.get_summary().channels.values():
            counts.setdefault(channel.topic, 0)
        for _schema, channel, _message in reader.iter_messages():
            counts[channel.topic] += 1
    return counts


# -- the table --------------------------------------------------------------------------------
@pytest.mark.parametrize("time_mode", TIME_MODES)
def test_the_table_has_every_topic_every_node_publishes(graph, time_mode):
    """Every node of the suite, with every optional publisher on (sensors and the estimate,
    the ros2_control commands, the reel joint): each topic it publishes (in the ROS graph) is
    in SUITE_TOPICS with its type, reliability and durability."""
    cfg = SENSORS
    common = [Parameter("time_mode", value=time_mode)]
    nodes = [
        PlantNode(context=graph.context,
                  parameter_overrides=mission_overrides(cfg, PLANT_KEYS) + common),
        ControllerNode(context=graph.context, parameter_overrides=common + [
            Parameter("ros2_control_controller_name", value=RC)]),
        ReleaseLogicNode(context=graph.context, parameter_overrides=common),
        EstimatorNode(context=graph.context, parameter_overrides=common + [
            Parameter("state_source", value="estimate")]),
        ReelDriverNode(context=graph.context, parameter_overrides=common),
    ]
    for node in nodes:
        graph.add(node)
    table = {absolute(t.name): t for t in suite_topics(RC)}
    probe = graph.probe

    def published():
        out = {}
        for node in nodes:
            for name, types in probe.get_publisher_names_and_types_by_node(
                    node.get_name(), node.get_namespace()):
                if name not in ROS_OWN and not name.endswith("/transition_event"):
                    out[name] = types
        return out

    assert graph.spin_until(lambda: len(published()) >= len(table) - 1)  # all but the config
    seen = published()
    missing = sorted(set(seen) - set(table))
    assert not missing, f"published but not in nodes.topics.SUITE_TOPICS: {missing}"
    for name, types in seen.items():
        assert types == [table[name].type], name
        wanted = table[name].profile(time_mode)
        for info in probe.get_publishers_info_by_topic(name):
            if info.node_name in {n.get_name() for n in nodes}:
                assert info.qos_profile.reliability == wanted.reliability, name
                assert info.qos_profile.durability == wanted.durability, name
    # and what the table has beyond them: the recorder's own
    assert set(table) - set(seen) == {CONFIG_TOPIC}


# -- mission --bag ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sensors_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("topics") / "sensors"
    summary = run_recorded_mission(SENSORS, path, "mcap", ros2_control_controller_name=RC)
    return path, summary


def test_mission_bag_holds_every_sensor_reading_estimate_and_command(sensors_bag):
    path, s = sensors_bag
    by_topic, estimator = s["messages_by_topic"], s["estimator"]
    expected = {
        "/tether/state": by_topic["state"] + s["state_resends"],
        "/tether/capsule_position": by_topic["capsule_position"],
        "/tether/tension": by_topic["tension"], "/tether/shape": by_topic["shape"],
        "/clock": by_topic["clock"], "/reel/command": by_topic["command"],
        f"/{RC}/commands": by_topic["ros2_control"], "/separation": by_topic["separation"],
        "/tether/state_estimate": estimator["published"]["state_estimate"],
        "/tether/state_estimate/covariance": estimator["published"]["covariance"],
        CONFIG_TOPIC: 1,
    }
    assert estimator["published"]["state_estimate"] > 1000
    # the recorder reads the covariance (it goes out only while it has a subscriber)
    assert estimator["published"]["covariance"] >= estimator["published"]["state_estimate"] - 50
    assert estimator["sensor_messages"] > 5000
    for counts in (_counts(path), _mcap_counts(path)):
        for topic, n in expected.items():
            assert counts[topic] == n, topic
        sensors = {t: n for t, n in counts.items() if t.startswith("/sensors/")}
        assert len(sensors) == 4 and all(sensors.values()), sensors
        assert sum(sensors.values()) == estimator["sensor_messages"]
        assert counts["/diagnostics"] > 0
        assert "/joint_states" in counts  # none published without a reel driver
    assert s["recorded"] == {t: n for t, n in _counts(path).items() if n}


def test_the_config_topic_is_latched_and_holds_the_config_and_versions(sensors_bag):
    path, s = sensors_bag
    with Bag(path) as bag:
        [(_topic, _type, _t, data)] = list(bag.raw([CONFIG_TOPIC]))
        record = mission_record(bag)
        assert record["source"] == "custom_data"
        assert bag.mcap_metadata(MCAP_METADATA_NAME)[CONFIG_KEY] == bag.custom_data[CONFIG_KEY]
    doc = json.loads(deserialize_message(data, String).data)
    assert doc["mission_config"] == SENSORS.as_dict() == record["config"]
    assert doc["time_mode"] == LOCKSTEP
    assert doc["versions"]["tether_deployer"] and doc["versions"]["rmw"] == s["rmw"]
    assert doc["versions"] == record["versions"]
    # its offered QoS in the bag: `ros2 bag play` offers it latched again (TRANSIENT_LOCAL = 1)
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    [offered] = [yaml.safe_load(t["topic_metadata"]["offered_qos_profiles"])
                 for t in info["topics_with_message_count"]
                 if t["topic_metadata"]["name"] == CONFIG_TOPIC]
    assert offered[0]["durability"] == 1 and offered[0]["reliability"] == 1


def _convert(src: Path, dst: Path, storage: str) -> None:
    script = Path(sys.executable).with_name("rosbags-convert")
    proc = subprocess.run([str(script), "--src", str(src), "--dst", str(dst), "--dst-storage",
                           storage], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_report_survives_rosbags_convert_mcap_sqlite3_mcap(sensors_bag, tmp_path):
    path, _s = sensors_bag
    original = report(path)
    _convert(path, tmp_path / "as_sqlite3", "sqlite3")
    _convert(tmp_path / "as_sqlite3", tmp_path / "back", "mcap")
    for converted in (tmp_path / "as_sqlite3", tmp_path / "back"):
        with Bag(converted) as bag:
            assert CONFIG_KEY not in bag.custom_data  # the converter dropped it
            assert mission_record(bag)["source"] == CONFIG_TOPIC
        got = report(converted)
        assert {k: v for k, v in got.items() if k != "bag"} == \
            {k: v for k, v in original.items() if k != "bag"}
    assert cli.main(["report", str(tmp_path / "back"), "--json"]) == 0


def test_an_mcap_bag_with_only_its_metadata_record_still_reports_its_mission(tmp_path):
    """No custom_data, no config topic (a tool that copies records but not metadata.yaml's
    custom_data): the MCAP Metadata record is read."""
    cfg = SENSORS.as_dict()
    custom = custom_data(cfg, "realtime", {"tether_deployer": "x"})
    with CrashSafeWriter(tmp_path / "b", mcap_metadata={MCAP_METADATA_NAME: custom}) as w:
        w.write(w.add_topic(STATE_TOPIC, "tether_deployer_msgs/msg/TetherState"), 1, b"")
    with Bag(tmp_path / "b") as bag:
        assert bag.custom_data == {}
        got = mission_record(bag)
    assert got["config"] == cfg and got["time_mode"] == "realtime"
    assert got["source"].startswith("the MCAP Metadata record")


def test_topics_and_exclude_choose_from_the_table(tmp_path):
    tiny = SENSORS.replace(time_limit_orbits=0.02)
    s = run_recorded_mission(tiny, tmp_path / "ex", exclude=["tether/shape", "/clock"],
                             topics=())
    counts = _counts(tmp_path / "ex")
    assert "/tether/shape" not in counts and "/clock" not in counts
    assert counts["/tether/state"] == s["messages_by_topic"]["state"] + s["state_resends"]
    assert counts["/sensors/tension"] > 0
    s = run_recorded_mission(tiny, tmp_path / "only", topics=["/tether/state", "separation"])
    assert set(_counts(tmp_path / "only")) == {"/tether/state", "/separation", CONFIG_TOPIC}


@pytest.mark.parametrize("args", [
    ["--topics", "/nope"], ["--exclude", "tether/state", "/tether_deployer/config"],
    ["--topics", f"/{RC}/commands"]])  # no ros2_control_controller_name: not recorded
def test_a_bad_topic_name_is_one_line_and_exit_2(tmp_path, args):
    bag = tmp_path / "bag"
    proc = subprocess.run([sys.executable, "-m", "tether_deployer", "mission", "--set",
                           "control_rate_hz=0.5", "--bag", str(bag), *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=60,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert args[-1] in proc.stderr and not bag.exists()
    assert "unrecognized" not in proc.stderr and ("not a topic of the suite" in proc.stderr
                                                  or "always recorded" in proc.stderr)


def test_topics_without_bag_is_refused(capsys):
    assert cli.main(["mission", "--topics", "/tether/state"]) == 2
    assert "--topics: needs --bag" in capsys.readouterr().err


# -- hil --bag ----------------------------------------------------------------------------------
def test_hil_bag_holds_joint_states_and_ros2_control_commands(tmp_path):
    from faultlab.campaign import short_config

    bag = tmp_path / "hil"
    s = run_hil(short_config(), bag=bag, storage="sqlite3",
                controller_parameters={"ros2_control_controller_name": RC},
                driver_parameters={"command_source": "ros2_control"})
    assert s["status"] == "released" and set(s["hil"]["exit_codes"].values()) == {0}
    counts = _counts(bag)
    assert s["recorded"] == {t: n for t, n in counts.items() if n}
    by_topic = s["messages_by_topic"]
    for topic, key in (("/tether/capsule_position", "capsule_position"),
                       ("/tether/tension", "tension"), ("/tether/shape", "shape"),
                       ("/clock", "clock"), ("/reel/command", "command"),
                       (f"/{RC}/commands", "command"), ("/separation", "separation")):
        assert counts[topic] == by_topic[key], (topic, counts, by_topic)
    assert counts[CONFIG_TOPIC] == 1 and counts["/diagnostics"] > 0
    # lockstep: the sample answering the command on state k is stamped t_k + dt; every one of
    # them is in the bag (the driver's idle repeats before the recorder matched need not be)
    dt_ns = round(1e9 / short_config().control_rate_hz)
    with Bag(bag) as b:
        stamps = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                  for _t, _ts, m in b.messages(["/joint_states"])}
        states = {m.step for _t, _ts, m in b.messages(["/tether/state"])}
    # every state (some twice: resent while the plant waited for a command or a sample)
    assert states == set(range(s["control_steps"] + 1)) == set(range(by_topic["state"]))
    assert counts["/tether/state"] >= by_topic["state"]
    answers = {(k + 1) * dt_ns for k in states if k < max(states)}
    assert len(answers) > 1000 and answers <= stamps
    got = report(bag)
    for key in ("status", "control_steps", "release", "hold", "librations"):
        assert got[key] == s[key], key


# -- the bulk take -------------------------------------------------------------------------------
def test_raw_queue_takes_bytes_and_receive_times_on_the_rclpy_it_was_checked_with(graph):
    versions = {metadata.version(d) for d in metadata.packages_distributions()["rclpy"]}
    assert versions <= RCLPY_CHECKED, (
        f"rclpy {versions}: check RawQueue (nodes/raw_take.py) against it, then extend "
        f"RCLPY_CHECKED")
    node = graph.probe
    pub = node.create_publisher(TetherState, "raw_queue_test", STATE_QOS[LOCKSTEP])
    sub = node.create_subscription(TetherState, "raw_queue_test", lambda _m: None,
                                   STATE_QOS[LOCKSTEP], raw=True)
    queue = RawQueue(sub)
    assert graph.spin_until(lambda: sub.get_publisher_count() == 1)
    before = time.time_ns()
    for step in range(3):
        pub.publish(TetherState(step=step))
    taken = []
    deadline = time.monotonic() + 5.0
    while len(taken) < 3 and time.monotonic() < deadline:
        queue.take_all(taken.append, "conn", time.time_ns)
        time.sleep(0.01)
    assert [deserialize_message(data, TetherState).step for _c, _t, data in taken] == [0, 1, 2]
    assert all(c == "conn" and before <= t <= time.time_ns() for c, t, _d in taken)
    queue.take_all(taken.append, "conn", time.time_ns)
    assert len(taken) == 3  # nothing more waiting

