"""`bag recover` on damaged and unclosed bags (no ROS graph: bags written by CrashSafeWriter or the
`mcap` library, then cut or corrupted as a crash or a bad disk leaves them).

Recovery must never leave less readable data than it found: every intact chunk around a corrupt
one is kept, what was lost is reported, a bag still being written is refused, and every bad
input is one line and exit status 2, never a traceback.
"""

import io
import os
import shutil
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader, breakup_chunk
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock

from tether_deployer import cli
from tether_deployer.bag import RECORDING_FILE, Bag, recover
from tether_deployer.bag.writer import CrashSafeWriter, qos_profile
from tether_deployer_msgs.msg import TetherState

ROOT = Path(__file__).resolve().parents[1]
STATE, CLOCK = "/tether/state", "/clock"
STATE_TYPE, CLOCK_TYPE = "tether_deployer_msgs/msg/TetherState", "rosgraph_msgs/msg/Clock"
T0 = 1_800_000_000_000_000_000


def _messages(n):
    """n states and n clocks, interleaved, 1 ms apart: (topic, timestamp, bytes)."""
    out = []
    state, clock = TetherState(), Clock()
    for i in range(n):
        state.step = i
        clock.clock.sec = i
        out.append((STATE, T0 + 2 * i * 1_000_000, serialize_message(state)))
        out.append((CLOCK, T0 + (2 * i + 1) * 1_000_000, serialize_message(clock)))
    return out


def _chunks(file: Path):
    """[(offset, record length, {topic: messages})] of a closed MCAP file's chunks."""
    with open(file, "rb") as f:
        summary = make_reader(f).get_summary()
    topics = {c.id: c.topic for c in summary.channels.values()}
    out = []
    data = file.read_bytes()
    for index in summary.chunk_indexes:
        stream = io.BytesIO(data[index.chunk_start_offset:
                                 index.chunk_start_offset + index.chunk_length])
        chunk = next(iter(StreamReader(stream, skip_magic=True, emit_chunks=True).records))
        counts = {}
        for record in breakup_chunk(chunk):
            if hasattr(record, "log_time"):
                counts[topics[record.channel_id]] = counts.get(topics[record.channel_id], 0) + 1
        out.append((index.chunk_start_offset, index.chunk_length, counts))
    return out


def unclosed_bag(folder: Path, n_flushes=8, per_flush=150, storage="mcap"):
    """A bag as a recorder SIGKILLed after its n_flushes-th flush leaves it: the flushed chunks,
    no summary, no metadata.yaml, RECORDING_FILE. Returns (folder, [(offset, length, counts)] of
    its chunks, the messages written)."""
    messages = _messages(n_flushes * per_flush)
    writer = CrashSafeWriter(folder, storage, custom_data={"k": "v"}, flush_interval_s=1e9)
    conns = {STATE: writer.add_topic(STATE, STATE_TYPE, qos_profile()),
             CLOCK: writer.add_topic(CLOCK, CLOCK_TYPE, qos_profile("best_effort", depth=1))}
    sidecar = (folder / RECORDING_FILE).read_text()
    per = 2 * per_flush
    for k in range(n_flushes):
        writer.write_many([(conns[t], ts, d) for t, ts, d in messages[k * per:(k + 1) * per]])
        writer.flush()
    writer.close()
    chunks = []
    if storage == "mcap":
        file = writer.file
        chunks = _chunks(file)
        last = chunks[-1]
        with open(file, "rb") as f:
            index = [i for i in make_reader(f).get_summary().chunk_indexes][-1]
        cut = index.chunk_start_offset + index.chunk_length + index.message_index_length
        assert cut == last[0] + last[1] + index.message_index_length
        with open(file, "r+b") as f:
            f.truncate(cut)
    (folder / "metadata.yaml").unlink()
    (folder / RECORDING_FILE).write_text(sidecar)
    return folder, chunks, messages


def _read(folder: Path):
    with Bag(folder) as bag:
        return [(topic, t, data) for topic, _type, t, data in bag.raw()]


def _corrupt(file: Path, offset: int, data: bytes):
    with open(file, "r+b") as f:
        f.seek(offset)
        f.write(data)


def test_unclosed_bag_is_completed_with_every_message(tmp_path):
    path, chunks, written = unclosed_bag(tmp_path / "b")
    assert len(chunks) == 8 and all(sum(c[2].values()) == 300 for c in chunks)  # no empty chunk
    result = recover(path)
    assert result["status"] == "recovered" and result["messages"] == len(written)
    assert result["lost"]["corrupt_chunks"] == 0 and result["kept"] is None
    assert _read(path) == [(t, ts, bytes(d)) for t, ts, d in written]
    assert sorted(os.listdir(path)) == ["b.mcap", "metadata.yaml"]
    with Bag(path) as bag:
        assert bag.custom_data == {"k": "v"} and bag.ros_distro == "jazzy"
    assert recover(path)["status"] == "complete"


@pytest.mark.parametrize("where", ["data", "length", "first"])
def test_corrupt_chunk_keeps_every_other_chunk_and_says_what_was_lost(tmp_path, where):
    """A chunk with damaged bytes (its CRC fails), or the first chunk, which holds the schema
    and channel records (then the channels come from RECORDING_FILE): the other chunks are all
    recovered, the original file is kept beside, and one line says what was lost. A damaged
    record length: the chunk's own fields frame it, its CRC checks, nothing is lost."""
    path, chunks, written = unclosed_bag(tmp_path / "b")
    file = path / "b.mcap"
    original = file.read_bytes()
    k = 0 if where == "first" else 3
    offset, length, counts = chunks[k]
    if where == "length":
        _corrupt(file, offset + 1, struct.pack("<Q", 10**12))
    else:
        _corrupt(file, offset + length // 2, b"\xde\xad\xbe\xef" * 4)
    lines = []
    result = recover(path, warn=lines.append)
    assert result["status"] == "recovered"
    if where == "length":  # framed by its own fields, its CRC checks: nothing lost
        assert result["messages"] == len(written) and result["lost"]["repaired_chunks"] == 1
        assert _read(path) == [(t, ts, bytes(d)) for t, ts, d in written]
        assert result["kept"] is None and not lines
        return
    lost = sum(counts.values())
    assert result["messages"] == len(written) - lost
    assert result["lost"]["corrupt_chunks"] == 1
    assert result["lost"]["by_topic"] == counts  # from its MessageIndex records
    kept_messages = _read(path)
    lost_range = set(range(sum(sum(c[2].values()) for c in chunks[:k]),
                           sum(sum(c[2].values()) for c in chunks[:k + 1])))
    assert kept_messages == [(t, ts, bytes(d)) for i, (t, ts, d) in enumerate(written)
                             if i not in lost_range]
    assert (path / "b.mcap.damaged").read_bytes()[:offset] == original[:offset]
    assert len(lines) == 1 and str(path) in lines[0] and "1 corrupt chunk" in lines[0]
    assert "b.mcap.damaged" in lines[0]


def test_bag_still_being_written_is_refused(tmp_path):
    """A recorder that holds its bag open (alive): recover refuses it and changes nothing; once
    the recorder is gone (SIGKILL: the kernel drops its lock) the bag recovers."""
    path = tmp_path / "live"
    code = (f"import sys, time\nfrom tether_deployer.bag.writer import CrashSafeWriter\n"
            f"w = CrashSafeWriter({str(path)!r})\nw.add_topic('/clock', {CLOCK_TYPE!r})\n"
            f"w.flush()\nprint('open', flush=True)\ntime.sleep(60)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                            cwd=ROOT)
    try:
        assert proc.stdout.readline().strip() == "open"
        before = {p.name: p.read_bytes() for p in path.iterdir()}
        with pytest.raises(ValueError, match="still being recorded") as err:
            recover(path)
        assert str(path) in str(err.value) and str(proc.pid) in str(err.value)
        assert {p.name: p.read_bytes() for p in path.iterdir()} == before
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    assert recover(path)["status"] == "recovered"


def test_renamed_bag_folder_recovers(tmp_path):
    path, _chunks, written = unclosed_bag(tmp_path / "b")
    renamed = tmp_path / "renamed"
    path.rename(renamed)
    assert recover(renamed)["messages"] == len(written)
    assert sorted(os.listdir(renamed)) == ["metadata.yaml", "renamed.mcap"]
    assert len(_read(renamed)) == len(written)


@pytest.mark.parametrize("damage", ["no topics", "no storage", "no file", "not a mapping",
                                    "not yaml", "topic without type", "empty"])
def test_sidecar_missing_a_field_still_recovers(tmp_path, damage):
    """The MCAP file holds the topics too (channels with offered_qos_profiles and
    topic_type_hash, schemas with the definitions): a sidecar lacking a field is filled in."""
    path, _chunks, written = unclosed_bag(tmp_path / "b")
    sidecar = path / RECORDING_FILE
    doc = yaml.safe_load(sidecar.read_text())
    if damage == "no topics":
        del doc["topics"]
    elif damage == "no storage":
        del doc["storage"]
    elif damage == "no file":
        del doc["file"]
    elif damage == "topic without type":
        del doc["topics"][0]["type"]
    text = {"not a mapping": "- a list\n", "not yaml": ": [ not yaml", "empty": ""}.get(
        damage, yaml.safe_dump(doc))
    sidecar.write_text(text)
    result = recover(path)
    assert result["messages"] == len(written)
    with Bag(path) as bag:
        assert bag.topics == {STATE: (STATE_TYPE, len(written) // 2),
                              CLOCK: (CLOCK_TYPE, len(written) // 2)}
        assert bag.hashes[STATE].startswith("RIHS01_")
    assert len(_read(path)) == len(written)


def _mcap_by_the_library(path: Path, compression, chunked=True):
    """An unclosed bag written the way rosbags or another MCAP writer does (the `mcap` library's
    Writer: zstd chunks, or no chunks at all), and the sidecar of the writer before this one
    (no channel ids, no file name). Returns the messages."""
    from mcap.writer import Writer

    from tether_deployer.bag.types import definition

    path.mkdir()
    messages = _messages(600)
    f = open(path / f"{path.name}.mcap", "wb")
    w = Writer(f, chunk_size=20_000, compression=compression, use_chunking=chunked)
    w.start(profile="ros2", library="another writer")
    channels = {}
    for topic, msgtype in ((STATE, STATE_TYPE), (CLOCK, CLOCK_TYPE)):
        schema = w.register_schema(msgtype, "ros2msg", definition(msgtype)[0].encode())
        channels[topic] = w.register_channel(topic, "cdr", schema, {})
    for topic, t, data in messages:
        w.add_message(channels[topic], t, data, t)
    w.flush()
    f.close()  # no finish(): killed
    (path / RECORDING_FILE).write_text(yaml.safe_dump({
        "storage": "mcap", "version": 8, "custom_data": {},
        "topics": [{"name": STATE, "type": STATE_TYPE, "qos": [{"reliability": "reliable"}]},
                   {"name": CLOCK, "type": CLOCK_TYPE}]}))
    return messages


def test_bad_zstd_chunk_is_skipped(tmp_path):
    from mcap.writer import CompressionType

    path = tmp_path / "z"
    messages = _mcap_by_the_library(path, CompressionType.ZSTD)
    file = path / "z.mcap"
    data = file.read_bytes()
    starts = []
    pos = 8
    while pos < len(data):  # the chunks' offsets: this bag has no summary
        op, length = struct.unpack_from("<BQ", data, pos)
        if op == 6:
            starts.append((pos, length))
        pos += 9 + length
    assert len(starts) > 4
    offset, length = starts[2]
    _corrupt(file, offset + 9 + length // 2, b"\x00" * 64)  # inside the compressed frame
    lines = []
    result = recover(path, warn=lines.append)
    assert result["lost"]["corrupt_chunks"] == 1
    assert 0 < result["lost"]["messages_in_corrupt_chunks"] < len(messages)
    assert result["messages"] == len(messages) - result["lost"]["messages_in_corrupt_chunks"]
    got = _read(path)
    assert len(got) == result["messages"]
    assert got[0] == (STATE, T0, bytes(messages[0][2])) and got[-1][2] == bytes(messages[-1][2])
    assert len(lines) == 1


def test_malformed_channel_record_is_skipped(tmp_path):
    """An unchunked MCAP whose Channel record is malformed (its topic length runs past the
    record): the stream reads again at the next record, and the channel's id comes from its
    place in the sidecar of the writer before (rosbags numbered them 1, 2, ...)."""
    from mcap.writer import CompressionType

    path = tmp_path / "c"
    messages = _mcap_by_the_library(path, CompressionType.NONE, chunked=False)
    file = path / "c.mcap"
    data = file.read_bytes()
    pos = 8
    while pos < len(data):
        op, length = struct.unpack_from("<BQ", data, pos)
        if op == 4:  # the first Channel: id, schema id, then the topic's length
            break
        pos += 9 + length
    _corrupt(file, pos + 9 + 4, struct.pack("<I", 0x7FFFFFFF))
    lines = []
    result = recover(path, warn=lines.append)
    assert result["topics"] == {STATE: 600, CLOCK: 600}
    assert result["lost"]["corrupt_bytes"] == 9 + length
    assert _read(path) == [(t, ts, bytes(d)) for t, ts, d in messages]
    assert len(lines) == 1 and "unreadable bytes" in lines[0]
    assert (path / "c.mcap.damaged").exists()


def test_all_corrupt_keeps_the_original(tmp_path):
    """Nothing readable (the data section overwritten): the original bytes stay, as .damaged;
    the bag reads as empty, and nothing was thrown away."""
    path, chunks, _written = unclosed_bag(tmp_path / "b", n_flushes=3)
    file = path / "b.mcap"
    original = file.read_bytes()
    _corrupt(file, chunks[0][0], os.urandom(len(original) - chunks[0][0]))
    damaged = file.read_bytes()
    lines = []
    result = recover(path, warn=lines.append)
    assert result["messages"] == 0
    assert (path / "b.mcap.damaged").read_bytes() == damaged
    assert len(lines) == 1


def test_sqlite3_unclosed_bag_recovers(tmp_path):
    path, _chunks, written = unclosed_bag(tmp_path / "s", storage="sqlite3")
    renamed = tmp_path / "s2"
    path.rename(renamed)
    assert recover(renamed)["messages"] == len(written)
    assert len(_read(renamed)) == len(written)
    assert sorted(os.listdir(renamed)) == ["metadata.yaml", "s2.db3"]


def test_custom_data_not_a_mapping_is_one_line(tmp_path, capsys):
    path, _chunks, _written = unclosed_bag(tmp_path / "b", n_flushes=1)
    recover(path)
    meta = path / "metadata.yaml"
    doc = yaml.safe_load(meta.read_text())
    doc["rosbag2_bagfile_information"]["custom_data"] = ["a", "list"]
    meta.write_text(yaml.safe_dump(doc))
    with pytest.raises(ValueError, match="custom_data") as err:
        Bag(path)
    assert str(path) in str(err.value)
    for command in (["report", str(path)], ["bag", "recover", str(path)]):
        assert cli.main(command) == 2
        stderr = capsys.readouterr().err
        assert stderr.count("\n") == 1 and str(path) in stderr and "custom_data" in stderr


def test_no_traceback_for_any_damage(tmp_path):
    """Every input above, and more, through the command line: exit 0 or 2, never a traceback,
    an error in one line naming the bag."""
    cases = {}
    path, chunks, _w = unclosed_bag(tmp_path / "ok")
    cases["ok"] = (path, 0)
    path, chunks, _w = unclosed_bag(tmp_path / "garbage_tail")
    with open(path / "garbage_tail.mcap", "ab") as f:
        f.write(os.urandom(5000))
    cases["garbage_tail"] = (path, 0)
    path = tmp_path / "not_mcap"
    path.mkdir()
    (path / "not_mcap.mcap").write_bytes(b"this is not an mcap file" * 40)
    (path / RECORDING_FILE).write_text("storage: mcap\n")
    cases["not_mcap"] = (path, 2)
    path = tmp_path / "no_storage_file"
    path.mkdir()
    (path / RECORDING_FILE).write_text("storage: mcap\n")
    cases["no_storage_file"] = (path, 2)
    path = tmp_path / "two_files"
    path.mkdir()
    (path / "a.mcap").write_bytes(b"")
    (path / "b.mcap").write_bytes(b"")
    (path / RECORDING_FILE).write_text("")
    cases["two_files"] = (path, 2)
    path, _chunks, _w = unclosed_bag(tmp_path / "bad_db", n_flushes=1, storage="sqlite3")
    (path / "bad_db.db3").write_bytes(b"SQLite format 3\x00" + os.urandom(3000))
    cases["bad_db"] = (path, 2)
    path, _chunks, _w = unclosed_bag(tmp_path / "only_magic", n_flushes=1)
    (path / "only_magic.mcap").write_bytes(b"\x89MCAP0\r\n")
    cases["only_magic"] = (path, 0)
    for name, (path, code) in cases.items():
        proc = subprocess.run([sys.executable, "-m", "tether_deployer", "bag", "recover",
                               str(path)], capture_output=True, text=True, cwd=ROOT, timeout=60)
        assert proc.returncode == code, (name, proc.stderr)
        assert "Traceback" not in proc.stderr, name
        if code:
            assert proc.stderr.count("\n") == 1 and str(path) in proc.stderr, (name, proc.stderr)
        else:
            assert proc.stdout.startswith(f"bag {path}: recovered"), (name, proc.stdout)
            assert proc.stderr.count("\n") <= 1, (name, proc.stderr)


def test_recovered_bag_is_decoded_by_rclpy(tmp_path):
    path, _chunks, written = unclosed_bag(tmp_path / "b", n_flushes=2)
    recover(path)
    states = [deserialize_message(d, TetherState).step for t, _ts, d in _read(path)
              if t == STATE]
    assert states == list(range(len(written) // 2))


def test_recover_does_not_touch_a_closed_bag(tmp_path):
    path = tmp_path / "closed"
    with CrashSafeWriter(path) as w:
        c = w.add_topic(CLOCK, CLOCK_TYPE)
        w.write(c, T0, serialize_message(Clock()))
    before = {p.name: p.read_bytes() for p in path.iterdir()}
    time.sleep(0.01)
    assert recover(path)["status"] == "complete"
    assert {p.name: p.read_bytes() for p in path.iterdir()} == before
    shutil.rmtree(path)
