"""rosbag2 bags of real missions: recording, reading back, crash recovery, report, plot, replay.

Real nodes, real bags: the missions run through the ROS 2 nodes (Fast DDS) at 0.5 Hz (about
7,500 lockstep steps), each on its own random DDS domain (101..199, discovery on this host).
The bags are read back with rosbags, with the `mcap` library (an independent MCAP reader), and
decoded with rclpy.
"""

import json
import os
import shutil
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message

from faultlab.rows import SHORT
from tether_deployer import cli
from tether_deployer.bag import RECORDING_FILE, Bag, recover
from tether_deployer.bag.mission import report
from tether_deployer.core.config import MissionConfig
from tether_deployer.nodes.recorded_mission import run_recorded_mission
from tether_deployer.nodes.runner import free_domain
from tether_deployer.nodes.runtime import make_executor
from tether_deployer.nodes.topics import COMMAND_QOS, COMMAND_TOPIC, STATE_QOS
from tether_deployer_msgs.msg import ReelCommand, TetherState

ROOT = Path(__file__).resolve().parents[1]
CFG = MissionConfig(control_rate_hz=0.5)
# a short full-model mission (faultlab.rows.SHORT) as `mission --set` arguments
SHORT_SETS = tuple(f"{k}={v}" for k, v in SHORT.items())
STATE_FIELDS = [name for name in TetherState.get_fields_and_field_types() if name != "header"]
# the keys of flight.simulate.MissionResult.summary(), plus the runner's that a bag gives too
SUMMARY_KEYS = ("model", "status", "turning_points", "librations", "hold", "release",
                "length_min_m", "length_max_m", "reel_length_min_m", "reel_length_max_m",
                "tension_min_n", "tension_max_n", "amplitude_max_deg", "orbits",
                "mission_time_s", "control_steps", "separation")


def _copy_state(msg) -> dict:
    out = {name: getattr(msg, name) for name in STATE_FIELDS}
    out["stamp"] = (msg.header.stamp.sec, msg.header.stamp.nanosec)
    return out


@pytest.fixture(scope="module")
def mission_bag(tmp_path_factory):
    """A recorded mission (MCAP): (bag path, the mission's summary, the published states)."""
    path = tmp_path_factory.mktemp("bags") / "mission"
    published = []
    summary = run_recorded_mission(CFG, path, "mcap",
                                   record_callback=lambda m: published.append(_copy_state(m)))
    return path, summary, published


def test_bag_holds_every_published_message(mission_bag):
    path, summary, published = mission_bag
    assert summary["status"] == "released"
    with Bag(path) as bag:
        assert bag.version == 8 and bag.storage == "mcap"
        counts = {name: n for name, (_t, n) in bag.topics.items()}
        by_topic = summary["messages_by_topic"]
        assert counts["/tether/state"] == by_topic["state"] + summary["state_resends"]
        for topic, key in (("/tether/capsule_position", "capsule_position"),
                           ("/tether/tension", "tension"), ("/tether/shape", "shape"),
                           ("/clock", "clock"),
                           ("/reel/command", "command"), ("/separation", "separation")):
            assert counts[topic] == by_topic[key], topic
        assert summary["recorded"]["/tether/state"] == counts["/tether/state"]
        states = [(data, msg) for (_topic, _type, _t, data), (_t2, _t3, msg) in zip(
            bag.raw(["/tether/state"]), bag.messages(["/tether/state"]), strict=True)]
    first = {}
    for data, msg in states:
        first.setdefault(msg.step, (data, msg))
    assert len(first) == len(published)
    for sample in published:
        data, msg = first[sample["step"]]
        ros = deserialize_message(data, TetherState)  # rclpy decodes the bag's bytes
        # the same message as rclpy serializes it (the padding bytes may differ: Fast-CDR
        # leaves them as they were in its buffer)
        assert deserialize_message(serialize_message(ros), TetherState) == ros
        assert len(serialize_message(ros)) == len(data)
        for name in STATE_FIELDS:
            assert getattr(ros, name) == sample[name], name
            assert getattr(msg, name) == sample[name], name  # rosbags decodes them the same
        assert (ros.header.stamp.sec, ros.header.stamp.nanosec) == sample["stamp"]


def test_type_hashes_and_definitions_are_rosidls(mission_bag):
    """Metadata hashes equal the RIHS01 hashes rosidl generated (share/<pkg>/msg/<T>.json)."""
    path, _summary, _published = mission_bag
    prefix = Path(sys.prefix) / "share"
    checked = 0
    with Bag(path) as bag:
        for conn in bag.connections():
            pkg, _msg, name = conn.msgtype.split("/")
            assert conn.msgdef.data.strip(), conn.msgtype  # definition embedded
            description = prefix / pkg / "msg" / f"{name}.json"
            if description.exists():
                hashes = json.loads(description.read_text())["type_hashes"]
                expected = next(h["hash_string"] for h in hashes
                                if h["type_name"] == conn.msgtype)
                assert bag.hashes[conn.topic] == expected == conn.digest, conn.msgtype
                checked += 1
    assert checked >= 5


def test_mcap_library_reads_it(mission_bag):
    """The `mcap` library (Foxglove's reader) reads the file with its summary, and the ros2
    profile, schemas and channels are there; rclpy decodes the messages."""
    from mcap.reader import make_reader

    path, summary, published = mission_bag
    with open(path / f"{path.name}.mcap", "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        info = reader.get_summary()
        topics = {c.topic: c for c in info.channels.values()}
        assert info.schemas[topics["/tether/state"].schema_id].encoding == "ros2msg"
        steps = [deserialize_message(m.data, TetherState).step
                 for _s, _c, m in reader.iter_messages(topics=["/tether/state"])]
    assert sorted(set(steps)) == [s["step"] for s in published]


def _doctor(file: Path) -> list[str]:
    """The errors a port of `mcap doctor --strict-message-order` (Foxglove's Go CLI) finds, plus
    one more: a chunk without messages. Records are read with the `mcap` library."""
    from mcap.records import (
        Channel,
        Chunk,
        ChunkIndex,
        DataEnd,
        Footer,
        Header,
        Message,
        MessageIndex,
        Schema,
        Statistics,
    )
    from mcap.stream_reader import StreamReader, breakup_chunk

    errors = []
    schemas, channels, summary_channels, summary_schemas = {}, {}, set(), set()
    chunk_at, chunk_indexes, stats = {}, [], None
    counts: dict[int, int] = {}
    max_log, min_log, n_messages = 0, None, 0
    in_summary = data_end = footer = False
    last_chunk = None  # (offset, {channel: sorted log times}) waiting for its MessageIndex
    index_times: dict[int, list] = {}

    def examine(record, summary):
        if isinstance(record, Schema):
            if not record.encoding or record.id == 0:
                errors.append(f"schema {record.id}: encoding {record.encoding!r}")
            if summary:
                summary_schemas.add(record.id)
                if record.id not in schemas:
                    errors.append(f"schema {record.id} only in the summary")
            elif record.id in schemas and schemas[record.id] != record:
                errors.append(f"schema {record.id} twice, different")
            else:
                schemas[record.id] = record
        elif isinstance(record, Channel):
            if record.schema_id and record.schema_id not in schemas:
                errors.append(f"channel {record.id} before its schema")
            if summary:
                summary_channels.add(record.id)
                if channels.get(record.id) != record:
                    errors.append(f"channel {record.id} in the summary differs")
            else:
                channels.setdefault(record.id, record)

    def close_chunk():
        nonlocal last_chunk
        if last_chunk is not None:
            offset, times = last_chunk
            for cid, t in times.items():
                if sorted(index_times.get(cid, [])) != t:
                    errors.append(f"chunk at {offset}: MessageIndex of channel {cid} differs")
        last_chunk = None
        index_times.clear()

    with open(file, "rb") as f:
        stream_pos = f.tell
        for record in StreamReader(f, emit_chunks=True, validate_crcs=True).records:
            if not isinstance(record, MessageIndex):
                close_chunk()
            if isinstance(record, Header):
                if not record.library:
                    errors.append("Header.library empty")
                if record.profile not in ("", "ros1", "ros2"):
                    errors.append(f"profile {record.profile!r}")
            elif isinstance(record, Chunk):
                offset = stream_pos() - 9 - (40 + len(record.compression) + len(record.data))
                inner = breakup_chunk(record, validate_crc=True)
                times: dict[int, list] = {}
                for r in inner:
                    if isinstance(r, Message):
                        if r.channel_id not in channels:
                            errors.append(f"message of channel {r.channel_id} before it")
                        if r.log_time < max_log:
                            errors.append(f"Message.log_time {r.log_time} on channel "
                                          f"{r.channel_id} < the latest {max_log}")
                        max_log = max(max_log, r.log_time)
                        min_log = r.log_time if min_log is None else min(min_log, r.log_time)
                        times.setdefault(r.channel_id, []).append(r.log_time)
                        counts[r.channel_id] = counts.get(r.channel_id, 0) + 1
                        n_messages += 1
                    else:
                        examine(r, False)
                logs = [t for ts in times.values() for t in ts]
                if not logs:
                    errors.append(f"chunk at {offset} has no messages")
                elif (min(logs), max(logs)) != (record.message_start_time,
                                                  record.message_end_time):
                    errors.append(f"chunk at {offset}: start/end times differ")
                chunk_at[offset] = record
                last_chunk = (offset, {c: sorted(t) for c, t in times.items()})
            elif isinstance(record, MessageIndex):
                if last_chunk is None:
                    errors.append("MessageIndex without a chunk before it")
                index_times[record.channel_id] = [t for t, _o in record.records]
            elif isinstance(record, Message):
                errors.append("a message outside the chunks")
            elif isinstance(record, ChunkIndex):
                chunk_indexes.append(record)
            elif isinstance(record, Statistics):
                stats = record
            elif isinstance(record, DataEnd):
                data_end = in_summary = True
            elif isinstance(record, Footer):
                footer = True
            else:
                examine(record, in_summary)
    close_chunk()
    if not (data_end and footer):
        errors.append("no DataEnd or Footer")
    for index in chunk_indexes:
        chunk = chunk_at.get(index.chunk_start_offset)
        if chunk is None:
            errors.append(f"chunk index points to {index.chunk_start_offset}: no chunk")
        elif (chunk.message_start_time, chunk.message_end_time, chunk.compression,
              len(chunk.data), chunk.uncompressed_size) != (
                index.message_start_time, index.message_end_time, index.compression,
                index.compressed_size, index.uncompressed_size):
            errors.append(f"chunk index of {index.chunk_start_offset} differs")
    if len(chunk_indexes) != len(chunk_at):
        errors.append("not every chunk is indexed")
    if set(counts) - summary_channels or {channels[c].schema_id for c in counts} - \
            summary_schemas:
        errors.append("a channel or schema of the chunks not in the summary")
    if stats is None or (stats.message_count, stats.message_start_time, stats.message_end_time,
                         dict(stats.channel_message_counts)) != (
            n_messages, min_log, max_log, {c: n for c, n in counts.items()}):
        errors.append("statistics differ")
    return errors


def test_mcap_doctor_strict_and_jazzys_conventions(mission_bag):
    """What Jazzy's recorder writes, checked with the `mcap` library and a port of `mcap doctor
    --strict-message-order`: messages in log-time order through the file, no empty chunk, the
    ros2 profile, the rosbag2 metadata record (ROS_DISTRO jazzy), channels with
    offered_qos_profiles and topic_type_hash (as metadata.yaml), schemas ros2msg."""
    import yaml
    from mcap.reader import make_reader

    path, _summary, _published = mission_bag
    file = path / f"{path.name}.mcap"
    assert _doctor(file) == []
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["ros_distro"] == "jazzy" and meta["version"] == 8
    stored = {t["topic_metadata"]["name"]: t["topic_metadata"]
              for t in meta["topics_with_message_count"]}
    with open(file, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        # rosbag2's, then the mission's record (bag.record: as metadata.yaml's custom_data)
        assert [(m.name, m.metadata) for m in reader.iter_metadata()] == [
            ("rosbag2", {"ROS_DISTRO": "jazzy"}), ("tether_deployer", meta["custom_data"])]
        info = reader.get_summary()
        assert info.statistics.chunk_count >= 2
        for channel in info.channels.values():
            schema = info.schemas[channel.schema_id]
            topic = stored[channel.topic]
            assert channel.message_encoding == "cdr" and schema.encoding == "ros2msg"
            assert schema.name == topic["type"]
            assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
            assert channel.metadata["topic_type_hash"] == topic["type_description_hash"]
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
            assert channel.metadata["offered_qos_profiles"] == topic["offered_qos_profiles"]
            assert yaml.safe_load(topic["offered_qos_profiles"])[0]["depth"] > 0
    separation = yaml.safe_load(stored["/separation"]["offered_qos_profiles"])[0]
    assert separation["durability"] == 1  # TRANSIENT_LOCAL: `ros2 bag play` offers it again


def test_recorder_waits_for_the_publishers_it_expects(tmp_path):
    """wait_for_publishers returns once the recorder's subscriptions have matched what it is
    told to expect (here a publisher in another participant), the shortfall on a timeout; the
    bag's type hash is the one the publisher announces (rclpy's graph API)."""
    from rclpy.parameter import Parameter

    from tether_deployer.nodes.recorder import RecorderNode

    domain = free_domain()
    contexts = [Context(), Context()]
    for context in contexts:
        rclpy.init(context=context, domain_id=domain)
    publisher_node = Node("early", context=contexts[0])
    recorder = RecorderNode(context=contexts[1], parameter_overrides=[
        Parameter("bag", value=str(tmp_path / "w")), Parameter("time_mode", value="realtime")])
    try:
        assert recorder.wait_for_publishers({"/tether/state": 1}, 0.2) == {"/tether/state": 0}
        pub = publisher_node.create_publisher(TetherState, "tether/state", STATE_QOS["realtime"])
        start = time.monotonic()
        assert recorder.wait_for_publishers({"/tether/state": 1, "/not/recorded": 3}, 10.0) == {}
        print(f"matched after {time.monotonic() - start:.3f} s")
        deadline = time.monotonic() + 10.0
        while pub.get_subscription_count() < 1:  # and the other way round, before publishing
            assert time.monotonic() < deadline
            time.sleep(0.01)
        msg = TetherState()
        pub.publish(msg)
        announced = str(publisher_node.get_publishers_info_by_topic("/tether/state")[0]
                        .topic_type_hash)
        executor = make_executor("events", context=contexts[1])
        executor.add_node(recorder)
        deadline = time.monotonic() + 5.0
        while recorder.counts["/tether/state"] < 1 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        executor.shutdown()
    finally:
        recorder.destroy_node()
        publisher_node.destroy_node()
        for context in contexts:
            rclpy.try_shutdown(context=context)
    with Bag(tmp_path / "w") as bag:
        assert bag.topics["/tether/state"][1] == 1
        assert bag.hashes["/tether/state"] == announced


def test_realtime_mission_bag_starts_with_the_first_state(tmp_path):
    """A realtime mission (BEST_EFFORT states, published from the first tick): the recorder has
    matched every publisher before the nodes spin, so the bag holds every state from the
    first one."""
    published = []
    summary = run_recorded_mission(CFG, tmp_path / "rt", "mcap", time_mode="realtime",
                                   wall_timeout_s=1.5,
                                   record_callback=lambda m: published.append(m.step))
    assert summary["status"] == "wall_timeout" and len(published) > 20
    with Bag(tmp_path / "rt") as bag:
        steps = [m.step for _topic, _t, m in bag.messages(["/tether/state"])]
        positions = bag.topics["/tether/capsule_position"][1]
    assert steps == published and positions == len(published)
    assert _doctor(tmp_path / "rt" / "rt.mcap") == []


def test_report_equals_the_missions_summary(mission_bag, capsys):
    path, summary, _published = mission_bag
    rep = report(path)
    for key in SUMMARY_KEYS:
        assert cli.to_json(rep[key]) == cli.to_json(summary[key]), key
    assert cli.main(["report", str(path), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    landing = printed["release"].pop("landing")  # the CLI's summaries add the landing
    assert landing["delivery"] == "landed"
    assert cli.to_json(printed["release"]) == cli.to_json(summary["release"])


def test_sqlite3_bag_and_its_report(tmp_path):
    import sqlite3

    summary = run_recorded_mission(CFG.replace(model="reduced"), tmp_path / "b", "sqlite3")
    with Bag(tmp_path / "b") as bag:
        assert bag.storage == "sqlite3" and bag.version == 8 and bag.ros_distro == "jazzy"
    db = sqlite3.connect(str(tmp_path / "b" / "b.db3"))
    try:  # rosbag2's schema version 4, as Jazzy's sqlite3 plugin writes it
        assert db.execute("SELECT schema_version, ros_distro FROM schema").fetchall() == [
            (4, "jazzy")]
        hashes = dict(db.execute("SELECT name, type_description_hash FROM topics"))
        assert hashes == bag.hashes
        assert db.execute("SELECT COUNT(*) FROM metadata").fetchone()[0] == 1
    finally:
        db.close()
    rep = report(tmp_path / "b")
    for key in SUMMARY_KEYS:
        assert cli.to_json(rep[key]) == cli.to_json(summary[key]), key


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def test_plot_writes_the_papers_figures(mission_bag, tmp_path, capsys):
    path, _summary, _published = mission_bag
    assert cli.main(["plot", str(path), "--out", str(tmp_path)]) == 0
    for name in ("fig2_alpha.png", "fig3_length.png", "fig4_tension.png"):
        png = tmp_path / name
        assert _png_size(png) == (800, 450)  # figsize 8 x 4.5 in at 100 dpi
        assert png.stat().st_size > 20_000


def _run_cli(*args, env=None, timeout=60):
    return subprocess.run([sys.executable, "-m", "tether_deployer", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT, env=env)


def test_missing_corrupt_or_unclosed_bag_is_one_line_and_exit_2(mission_bag, tmp_path, capsys):
    missing = tmp_path / "nothing"
    proc = _run_cli("report", str(missing))
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and str(missing) in proc.stderr
    corrupt = tmp_path / "corrupt"
    shutil.copytree(mission_bag[0], corrupt)
    mcap = corrupt / f"{mission_bag[0].name}.mcap"
    mcap.write_bytes(b"this is not an mcap file" * 100)
    (corrupt / f"{mission_bag[0].name}.mcap").rename(corrupt / "corrupt.mcap")
    (corrupt / "metadata.yaml").write_text((corrupt / "metadata.yaml").read_text()
                                           .replace(f"{mission_bag[0].name}.mcap", "corrupt.mcap"))
    unclosed = tmp_path / "unclosed"
    unclosed.mkdir()
    (unclosed / RECORDING_FILE).write_text("storage: mcap\n")
    garbage = tmp_path / "garbage"
    garbage.mkdir()
    (garbage / "metadata.yaml").write_text(": not yaml [")
    for bag in (corrupt, unclosed, garbage, missing):
        for command in (["report", str(bag)], ["plot", str(bag), "--out", str(tmp_path / "p")],
                        ["replay", str(bag)]):
            assert cli.main(command) == 2, (command, bag)
            err = capsys.readouterr().err
            assert err.count("\n") == 1 and str(bag) in err, err
    assert cli.main(["bag", "recover", str(missing)]) == 2
    assert "recover" in _run_cli("report", str(unclosed)).stderr


# -- crash safety -------------------------------------------------------------------------------
def _domain_env(domain: int) -> dict:
    return {**os.environ, "ROS_DOMAIN_ID": str(domain),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_sigkilled_recorder_loses_at_most_a_second(tmp_path, storage):
    """A real recorder process, SIGKILLed while 400 states/s arrive; `bag recover` completes the
    bag, which holds every state up to at most about 1 s before the kill (flush every 0.5 s)."""
    domain = free_domain()
    path = tmp_path / "crash"
    recorder = subprocess.Popen(
        [sys.executable, "-m", "tether_deployer.nodes.recorder", "--ros-args",
         "-p", f"bag:={path}", "-p", f"storage:={storage}", "-p", "flush_interval_s:=0.5"],
        env=_domain_env(domain), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    node = Node("crash_publisher", context=context)
    try:
        pub = node.create_publisher(TetherState, "tether/state", STATE_QOS["lockstep"])
        deadline = time.monotonic() + 20.0
        while pub.get_subscription_count() < 1:
            assert time.monotonic() < deadline and recorder.poll() is None, "no recorder"
            time.sleep(0.05)
        # matched both ways: the publisher sees the subscription first; the recorder's reader
        # drops what comes before it has matched this writer (0.3 s was short under load)
        time.sleep(1.0)
        msg = TetherState()
        sent = []  # wall time of each step
        start = time.monotonic()
        kill_at = start + 2.2
        killed = None
        step = 0
        while time.monotonic() < kill_at + 0.5:
            msg.step = step
            msg.alpha_rad = step * 1e-3
            pub.publish(msg)
            sent.append(time.monotonic())
            step += 1
            if killed is None and time.monotonic() >= kill_at:
                recorder.send_signal(signal.SIGKILL)
                killed = time.monotonic()
            time.sleep(0.0025)
        recorder.wait(10)
    finally:
        if recorder.poll() is None:
            recorder.kill()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert recorder.returncode == -signal.SIGKILL
    assert not (path / "metadata.yaml").exists() and (path / RECORDING_FILE).exists()
    assert cli.main(["bag", "recover", str(path)]) == 0
    assert recover(path)["status"] == "complete"  # now closed: nothing more to do
    with Bag(path) as bag:
        steps = [m.step for _topic, _t, m in bag.messages(["/tether/state"])]
    assert steps == list(range(len(steps))), "a gap: messages lost before the crash"
    sent_before_kill = sum(1 for t in sent if t < killed)
    lost_s = killed - sent[steps[-1]]
    print(f"{storage}: {len(steps)} of {sent_before_kill} states before the kill kept, "
          f"last one {lost_s:.2f} s before it")
    assert len(steps) > 0.4 * sent_before_kill
    assert lost_s <= 1.0


def test_cli_mission_bag_report_agrees_with_what_it_printed(tmp_path, capsys):
    bag = tmp_path / "cli"
    proc = _run_cli("mission", "--set", "control_rate_hz=0.5", "--bag", str(bag), "--json")
    assert proc.returncode == 0, proc.stderr
    assert "\r" not in proc.stderr  # no progress bar: stderr is not a terminal
    printed = json.loads(proc.stdout)
    assert printed["bag"] == str(bag)
    assert cli.main(["report", str(bag), "--json"]) == 0
    reported = json.loads(capsys.readouterr().out)
    for key in SUMMARY_KEYS:
        assert reported[key] == printed[key], key
    again = _run_cli("mission", "--set", "control_rate_hz=0.5", "--bag", str(bag))
    assert again.returncode == 2 and again.stderr.count("\n") == 1  # exists: not overwritten
    assert "exists" in again.stderr


# the release record's entries that depend on the mother's radial rate, which TetherState does
# not carry (bag.mission takes the orbit's; the plant's integrated one differs by ~1e-11 m/s)
RADIAL_RATE_KEYS = ("capsule_velocity_mps", "entry", "delta_h_two_body_m", "perigee_radius_m",
                    "perigee_altitude_m", "delta_h_coast_m", "orbit_radial_rate_mps",
                    "true_anomaly_rate_rad_s")  # the last three: exact gravity's coast


def _flat(value):
    if isinstance(value, dict):
        return [x for v in value.values() for x in _flat(v)]
    if isinstance(value, list):
        return [x for v in value for x in _flat(v)]
    return [value]


@pytest.mark.parametrize("fidelity", [("gravity=exact", "eccentricity=0.01"), ("gravity=exact_j2",),
                                      ("model=beads", "tether_segments=4")],
                         ids=["exact-eccentric", "exact_j2", "beads"])
def test_bag_of_an_exact_gravity_or_beads_mission_reports_its_release(tmp_path, capsys,
                                                                      fidelity):
    """The bag's report is the mission's on the dynamics its config chose (core.fidelity): at
    exact gravity the mother's own orbit radius and true-anomaly rate (on an eccentric orbit the
    integrated one's, not Kepler's; with J2 its theta_dot is 0.15 % above the linearised
    orbit's: 18 km of perigee), and a beads mission has a report (it raised ValueError)."""
    bag = tmp_path / "bag"
    sets = [x for kv in (*SHORT_SETS, *fidelity) for x in ("--set", kv)]
    proc = _run_cli("mission", *sets, "--bag", str(bag), "--json", timeout=120)
    assert proc.returncode == 0, proc.stderr
    printed = json.loads(proc.stdout)
    assert printed["status"] == "released"
    assert cli.main(["report", str(bag), "--json"]) == 0
    reported = json.loads(capsys.readouterr().out)
    for key in SUMMARY_KEYS:
        if key != "release":
            assert reported[key] == printed[key], key
    release, expected = reported["release"], printed["release"]
    assert release.keys() == expected.keys()
    # an inclined J2 mother's R_dot is not the conic's and TetherState has none: the bag's is
    # the derivative of the published radii (core.inertial.radial_rate_from_radii): mm in the
    # two-body dh, 0.2 m in the integrated coast's perigee (its rtol 1e-11 on a nearby state)
    rel, tol = (1e-7, 0.5) if "gravity=exact_j2" in fidelity else (1e-9, 1e-9)
    for key, value in expected.items():
        if key == "landing":  # from the capsule's state: the radial rate's 1e-11 m/s through
            # the descent's adaptive steps (1e-6: 11 m of 11,000 km downrange); J2's R_dot from
            # the radii moves the coast by 0.03 s (1e-4: 1 km)
            land_rel = 1e-4 if "gravity=exact_j2" in fidelity else 1e-6
            for name, x in value.items():
                assert release[key][name] == (pytest.approx(x, rel=land_rel, abs=1e-6)
                                              if isinstance(x, float) else x), name
        elif key in RADIAL_RATE_KEYS:
            assert _flat(release[key]) == pytest.approx(_flat(value), rel=rel, abs=tol), key
        else:
            assert release[key] == value, key


def test_sigkilled_mission_leaves_a_closed_bag(tmp_path):
    """`mission --bag` writes in a child process, which closes the bag when the mission process
    dies: the bag is complete, and ends at most about 1 s before the kill."""
    bag = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "tether_deployer", "mission", "--bag",
                             str(bag)], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30.0
        while not (bag / RECORDING_FILE).exists():
            assert time.monotonic() < deadline and proc.poll() is None
            time.sleep(0.05)
        time.sleep(2.5)
        assert proc.poll() is None
        proc.send_signal(signal.SIGKILL)
        killed_ns = time.time_ns()
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    deadline = time.monotonic() + 20.0
    while not (bag / "metadata.yaml").exists():
        assert time.monotonic() < deadline, "the writer process did not close the bag"
        time.sleep(0.05)
    time.sleep(0.2)
    with Bag(bag) as b:
        stamped = [(t, m.step) for _topic, t, m in b.messages(["/tether/state"])]
    steps = [s for _t, s in stamped]
    assert steps[0] == 0 and sorted(set(steps)) == list(range(steps[-1] + 1))
    lost_s = (killed_ns - stamped[-1][0]) * 1e-9
    print(f"mission killed: {len(set(steps))} states kept, the last {lost_s:.2f} s before it")
    assert len(steps) > 1000 and lost_s <= 1.0


# -- replay -------------------------------------------------------------------------------------
def test_replay_into_a_controller(mission_bag):
    """`tether-deployer replay` feeds the recorded states (marked as replayed) to a real
    controller node told to take them (accept_replayed_states), whose reel commands answer
    them: rate = -lambda alpha_rate (clamped) for every pumping command."""
    from rclpy.parameter import Parameter

    from tether_deployer.nodes.controller import CONTROLLER_KEYS, ControllerNode
    from tether_deployer.nodes.params import mission_overrides

    path, _summary, published = mission_bag
    states = {s["step"]: s for s in published}
    domain = free_domain()
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    executor = make_executor("events", context=context)
    controller = ControllerNode(context=context, parameter_overrides=mission_overrides(
        CFG, CONTROLLER_KEYS) + [Parameter("accept_replayed_states", value=True)])
    probe = Node("probe", context=context)
    commands = []
    probe.create_subscription(ReelCommand, COMMAND_TOPIC,
                              lambda m: commands.append((m.state_step, m.mode, m.reel_rate_mps)),
                              COMMAND_QOS)
    for node in (controller, probe):
        executor.add_node(node)
    proc = subprocess.Popen([sys.executable, "-m", "tether_deployer", "replay", str(path),
                             "--rate", "0.5", "--wait-subscribers", "1", "--json"],
                            env=_domain_env(domain), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60.0
        while proc.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
        executor.shutdown()
        for node in (controller, probe):
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert proc.returncode == 0, err
    replayed = json.loads(out)
    assert replayed["/tether/state"] >= len(published)
    rate_commands = [c for c in commands if c[1] == ReelCommand.MODE_RATE]
    print(f"replay: {replayed['/tether/state']} states, {len(commands)} commands answered them "
          f"({len(rate_commands)} pumping)")
    assert len(commands) > 0.5 * len(published) and len(rate_commands) > 1000
    for step, _mode, rate in rate_commands:
        expected = -CFG.lambda_m * states[step]["alpha_rate_rad_s"]
        expected = max(-CFG.reel_rate_max_mps, min(CFG.reel_rate_max_mps, expected))
        assert rate == pytest.approx(expected, rel=1e-12, abs=1e-15), step


# -- progress -----------------------------------------------------------------------------------
class _Stream:
    def __init__(self, tty):
        self.tty, self.text = tty, ""

    def isatty(self):
        return self.tty

    def write(self, text):
        self.text += text

    def flush(self):
        pass


def test_progress_bar_only_on_a_terminal():
    """cli.progress_bar (tqdm): drawn on a terminal and full at the end even when the work ends
    early (a mission released before its time limit); on anything else nothing is written."""
    for tty in (True, False):
        stream = _Stream(tty)
        with cli.progress_bar(100.0, "mission", file=stream) as to:
            assert (to is not None) == tty
            for t in range(0, 61, 10):
                if to is not None:
                    to(t)
        if tty:
            assert "\rmission [" in stream.text and "100.0%" in stream.text
            assert stream.text.endswith("\n")
        else:
            assert stream.text == ""
