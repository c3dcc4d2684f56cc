"""`tether-deployer bag recover DIR`: complete a bag whose recorder did not close it.

CrashSafeWriter (bag.writer) leaves, at any moment, a storage file whose data up to the last
flush is on disk, and RECORDING_FILE with the topics, types, hashes, definitions, QoS and MCAP
channel ids. recover:
  - refuses a bag that is still being written: the recorder holds an flock on its storage
    file (the kernel drops it when the recorder dies);
  - finds the storage file from RECORDING_FILE, or the one *.mcap / *.db3 in the folder (a
    renamed bag folder is recovered too);
  - reads every message that reached the disk. mcap: the file is read as a stream of records
    with the `mcap` library (StreamReader; no summary or footer needed). Each Chunk is taken
    apart on its own (mcap's breakup_chunk, CRC checked): a corrupt chunk (bad CRC, bad zstd
    or lz4 data, malformed records inside) is skipped and counted with the messages its
    MessageIndex records say it held; a corrupt record outside a chunk (a malformed Channel,
    a damaged length) makes the reader look for the next intact Chunk and go on from there;
    the last record cut short by the crash is the truncated tail. sqlite3: every committed
    row (sqlite rolls back the unfinished transaction);
  - takes the topics from RECORDING_FILE and, where it lacks them or a field, from the
    storage file (MCAP channels and schemas; sqlite3's topics and message_definitions);
  - writes the recovered bag with CrashSafeWriter beside the original (a hidden folder next to
    the bag), reads it back and counts its messages, and only if it holds at least as many
    as were readable in the original does it move the new storage file and metadata.yaml in
    and remove RECORDING_FILE. When anything was lost (a corrupt chunk, messages of an unknown
    channel) the original storage file is kept in the bag folder as <name>.damaged.
Every failure is a ValueError naming the bag (one line); nothing is changed then. What was lost
is returned ('lost') and said in one line on stderr.
"""

from __future__ import annotations

import fcntl
import io
import os
import shutil
import sqlite3
import struct
import sys
from pathlib import Path

import yaml

from .writer import (
    METADATA_VERSION,
    RECORDING_FILE,
    STORAGES,
    SUFFIXES,
    BagWriteError,
    CrashSafeWriter,
    disk_problem,
    dump_qos,
    fsync_path,
    qos_profile,
)

MCAP_MAGIC = b"\x89MCAP0\r\n"
OP_MESSAGE, OP_CHUNK = 0x05, 0x06
_KNOWN_OPS = set(range(0x01, 0x10))  # the MCAP record opcodes (Header .. DataEnd)
_HEADER = struct.Struct("<BQ")
_CHUNK_FIXED = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression length
DAMAGED_SUFFIX = ".damaged"


def recover(path: str | Path, *, warn=None) -> dict:
    """Complete the unclosed bag at path. Returns {'status', 'messages', 'topics': {name: n},
    'lost': {...}, 'kept': file or None, 'notes': [...]}.

    status 'complete' (nothing to do: the bag was closed) or 'recovered'. ValueError (naming the
    bag) when it cannot be done. warn(line): where the one line saying what was lost goes
    (default: stderr).
    """
    from .reader import Bag

    path = Path(path)
    if not path.is_dir():
        raise ValueError(f"bag {path}: no such bag folder")
    sidecar = path / RECORDING_FILE
    if not sidecar.exists():
        with Bag(path) as bag:  # closed already (or not ours): it must read
            return {"status": "complete", "messages": bag.message_count,
                    "topics": {k: v[1] for k, v in bag.topics.items()}, "lost": {},
                    "kept": None, "notes": []}
    notes: list[str] = []
    doc = _load_sidecar(sidecar, notes)
    data_file, storage = _find_storage(path, doc)
    with _Lock(path, data_file, doc):
        if (path / "metadata.yaml").exists():  # closed, but the sidecar was left behind
            try:
                with Bag(path) as bag:
                    result = {"status": "complete", "messages": bag.message_count,
                              "topics": {k: v[1] for k, v in bag.topics.items()}, "lost": {},
                              "kept": None, "notes": [f"removed a stale {RECORDING_FILE}"]}
                sidecar.unlink()
                return result
            except ValueError:
                notes.append("metadata.yaml did not read: recovered from the storage file")
        if storage == "mcap":
            salvage = _salvage_mcap(data_file)
        else:
            salvage = _salvage_sqlite(data_file)
        topics = _merge_topics(doc, salvage, notes)
        messages = salvage["messages"]
        by_channel = {t["channel_id"]: t["name"] for t in topics if t.get("channel_id")}
        unknown = 0
        kept_messages = []
        for cid, timestamp, data in messages:
            name = by_channel.get(cid)
            if name is None:
                unknown += 1
            else:
                kept_messages.append((name, timestamp, data))
        kept_messages.sort(key=lambda m: m[1])
        lost = dict(salvage["lost"])
        if unknown:
            lost["unknown_channel_messages"] = unknown
        result = _rewrite(path, data_file, storage, doc, topics, kept_messages, lost)
    result["notes"] = notes + result["notes"]
    line = lost_line(path, result)
    if line:
        (warn or _stderr)(line)
    return result


def _stderr(line: str) -> None:
    print(line, file=sys.stderr)


def lost_line(path: Path, result: dict) -> str:
    """One line saying what recover could not bring back (empty: nothing but, at most, the
    record the crash cut short)."""
    lost = result.get("lost") or {}
    parts = []
    if lost.get("corrupt_chunks"):
        n = lost["corrupt_chunks"]
        counted = lost.get("messages_in_corrupt_chunks")
        parts.append(f"{n} corrupt chunk{'s' if n != 1 else ''}" + (
            f" ({counted} messages by their index: " + ", ".join(
                f"{t} {c}" for t, c in sorted(lost.get("by_topic", {}).items())) + ")"
            if counted else ""))
    if lost.get("corrupt_bytes"):
        parts.append(f"{lost['corrupt_bytes']} unreadable bytes between records")
    if lost.get("unknown_channel_messages"):
        parts.append(f"{lost['unknown_channel_messages']} messages of an unknown channel")
    if not parts:
        return ""
    kept = result.get("kept")
    return (f"bag {path}: recovered {result['messages']} messages; lost " + "; ".join(parts)
            + (f"; the original storage file is kept as {kept}" if kept else ""))


# -- the sidecar and the storage file -----------------------------------------------------------
def _load_sidecar(sidecar: Path, notes: list) -> dict:
    try:
        doc = yaml.safe_load(sidecar.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        notes.append(f"{RECORDING_FILE} unreadable ({' '.join(str(exc).split())[:80]}): "
                     f"topics from the storage file")
        return {}
    if not isinstance(doc, dict):
        notes.append(f"{RECORDING_FILE} is not a mapping: topics from the storage file")
        return {}
    return doc


def _find_storage(path: Path, doc: dict) -> tuple[Path, str]:
    storage = doc.get("storage")
    name = doc.get("file")
    if isinstance(name, str) and name and "/" not in name and (path / name).is_file():
        file = path / name
    else:
        suffixes = [SUFFIXES[storage]] if storage in STORAGES else list(SUFFIXES.values())
        files = sorted(f for f in path.iterdir() if f.is_file() and f.suffix in suffixes)
        if not files:
            want = " or ".join(f"*{s}" for s in suffixes)
            raise ValueError(f"bag {path}: no storage file ({want}) in the folder")
        if len(files) > 1:
            raise ValueError(f"bag {path}: more than one storage file "
                             f"({', '.join(f.name for f in files)}): which one is the bag's?")
        file = files[0]
    found = {v: k for k, v in SUFFIXES.items()}.get(file.suffix)
    if storage not in STORAGES:
        storage = found
    if found != storage:
        raise ValueError(f"bag {path}: {RECORDING_FILE} says storage {storage!r} but the file "
                         f"is {file.name}")
    return file, storage


class _Lock:
    """Holds the recorder's flock on the storage file for the recovery: refused if a recorder
    (alive) holds it."""

    def __init__(self, path: Path, file: Path, doc: dict):
        self.path, self.file, self.doc = path, file, doc
        self.fd = -1

    def __enter__(self):
        try:
            self.fd = os.open(self.file, os.O_RDONLY)
        except OSError as exc:
            raise ValueError(f"bag {self.path}: cannot open {self.file.name}: "
                             f"{exc.strerror}") from None
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(self.fd)
            pid = self.doc.get("pid")
            who = f" (process {pid})" if isinstance(pid, int) else ""
            raise ValueError(f"bag {self.path}: still being recorded: its recorder{who} holds "
                             f"the lock on {self.file.name}; stop the recorder (Ctrl-C closes "
                             f"the bag) instead of recovering it") from None
        return self

    def __exit__(self, *exc):
        os.close(self.fd)
        return False


# -- mcap ---------------------------------------------------------------------------------------
def _salvage_mcap(file: Path) -> dict:
    """Every readable message of an MCAP file, read as a stream (no summary needed).

    Returns {'messages': [(channel id, log time, bytes)], 'channels': {id: Channel},
    'schemas': {id: Schema}, 'lost': {...}}.
    """
    from mcap.records import Channel, Chunk, Message, MessageIndex, Schema
    from mcap.stream_reader import StreamReader, breakup_chunk

    try:
        buf = file.read_bytes()
    except OSError as exc:
        raise ValueError(f"bag {file.parent}: cannot read {file.name}: {exc.strerror}") from None
    if not buf.startswith(MCAP_MAGIC):
        raise ValueError(f"bag {file.parent}: {file.name} is not an MCAP file")
    size = len(buf)
    channels: dict[int, Channel] = {}
    schemas: dict[int, Schema] = {}
    messages: list = []
    lost = {"corrupt_chunks": 0, "messages_in_corrupt_chunks": 0, "by_topic": {},
            "corrupt_bytes": 0, "truncated_tail_bytes": 0}
    bad_chunk_index = False  # the MessageIndex records after a corrupt chunk count its losses
    lost_channels: dict[int, int] = {}
    stream = io.BytesIO(buf)
    pos = len(MCAP_MAGIC)
    while pos < size:
        problem = _frame_problem(buf, pos)
        if not problem:
            (length,) = struct.unpack_from("<Q", buf, pos + 1)
            end = pos + 9 + length
            stream.seek(pos)
            try:
                record = next(iter(StreamReader(stream, skip_magic=True, emit_chunks=True,
                                                record_size_limit=size).records))
                if stream.tell() != end:  # its fields ran past its length
                    record = None
            except Exception:  # noqa: BLE001 - a malformed record (mcap raises several kinds)
                record = None
            if record is None:
                problem = "corrupt"
        if problem and buf[pos] == OP_CHUNK:
            # A chunk whose record length is damaged: its own fields may still frame it, and
            # its CRC says whether the records inside are intact.
            repaired = _reframe_chunk(buf, pos)
            if repaired is not None:
                got, inner_channels, inner_schemas, pos = repaired
                messages.extend(got)
                for r in inner_channels:
                    channels.setdefault(r.id, r)
                for r in inner_schemas:
                    schemas.setdefault(r.id, r)
                lost["repaired_chunks"] = lost.get("repaired_chunks", 0) + 1
                bad_chunk_index = False
                continue
        if problem:
            # A damaged record (or length field): go on at the next place where records read
            # again. The MessageIndex records after a damaged chunk still count its messages.
            # The chunk the crash (or a full disk) cut short is the tail: the records of it that
            # reached the disk (uncompressed) are read on as they are.
            tail = problem == "truncated" and _cut_short(buf, pos)
            nxt = _resync(buf, pos + 1)
            if nxt is None or tail:
                if tail:  # the record the crash cut short
                    lost["truncated_tail_bytes"] = lost["truncated_tail_bytes"] or size - pos
                else:
                    lost["corrupt_bytes"] += size - pos
                if nxt is None:
                    break
                bad_chunk_index = False
            elif buf[pos] == OP_CHUNK:
                lost["corrupt_chunks"] += 1
                bad_chunk_index = True
            else:
                lost["corrupt_bytes"] += nxt - pos
                bad_chunk_index = False
            pos = nxt
            continue
        pos = end
        if isinstance(record, Chunk):
            bad_chunk_index = False
            try:
                if len(record.data) != length - _CHUNK_FIXED.size - 8 - len(
                        record.compression.encode()):
                    raise ValueError("chunk data length does not fit its record")
                inner = breakup_chunk(record, validate_crc=True)
                got = []
                for r in inner:
                    if isinstance(r, Message):
                        got.append((r.channel_id, r.log_time, r.data))
                    elif isinstance(r, Channel):
                        channels.setdefault(r.id, r)
                    elif isinstance(r, Schema):
                        schemas.setdefault(r.id, r)
                messages.extend(got)
            except Exception:  # noqa: BLE001 - CRC, zstd/lz4, struct, unicode errors
                lost["corrupt_chunks"] += 1
                bad_chunk_index = True
        elif isinstance(record, MessageIndex):
            if bad_chunk_index:
                lost_channels[record.channel_id] = (lost_channels.get(record.channel_id, 0)
                                                    + len(record.records))
        else:
            bad_chunk_index = False
            if isinstance(record, Message):
                messages.append((record.channel_id, record.log_time, record.data))
            elif isinstance(record, Channel):
                channels.setdefault(record.id, record)
            elif isinstance(record, Schema):
                schemas.setdefault(record.id, record)
    lost["messages_in_corrupt_chunks"] = sum(lost_channels.values())
    lost["lost_channels"] = lost_channels
    return {"messages": messages, "channels": channels, "schemas": schemas, "lost": lost}


def _reframe_chunk(buf: bytes, pos: int):
    """(messages, channels, schemas, end) of the chunk at pos framed by its own fields (the
    record length ignored) when its CRC (not 0) checks; else None."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Channel, Chunk, Message, Schema
    from mcap.stream_reader import breakup_chunk

    at = pos + 9 + _CHUNK_FIXED.size
    if at + 8 > len(buf):
        return None
    _s, _e, _u, crc, clen = _CHUNK_FIXED.unpack_from(buf, pos + 9)
    if crc == 0 or clen > 4 or at + clen + 8 > len(buf):
        return None
    (dlen,) = struct.unpack_from("<Q", buf, at + clen)
    end = at + clen + 8 + dlen
    if buf[at:at + clen] not in (b"", b"zstd", b"lz4") or end > len(buf):
        return None
    try:
        chunk = Chunk.read(ReadDataStream(io.BytesIO(buf[pos + 9:end])))
        inner = breakup_chunk(chunk, validate_crc=True)
    except Exception:  # noqa: BLE001 - not a chunk after all
        return None
    return ([(r.channel_id, r.log_time, r.data) for r in inner if isinstance(r, Message)],
            [r for r in inner if isinstance(r, Channel)],
            [r for r in inner if isinstance(r, Schema)], end)


def _cut_short(buf: bytes, pos: int) -> bool:
    """The record at pos (past the end of the file) looks like one a crash cut short: its
    header cut, or a length a writer writes (under 64 MiB; damage gives any 8 bytes), and a
    chunk's own data length past the end too."""
    if pos + 9 > len(buf):
        return True
    op, length = _HEADER.unpack_from(buf, pos)
    if length >= 64 << 20:
        return False
    return op != OP_CHUNK or _runs_past_the_end(buf, pos)


def _runs_past_the_end(buf: bytes, pos: int) -> bool:
    """The chunk at pos is cut short: its own data length, too, ends past the end of the file
    (a damaged record length alone would not)."""
    at = pos + 9 + _CHUNK_FIXED.size
    if at + 8 > len(buf):
        return True
    clen = _CHUNK_FIXED.unpack_from(buf, pos + 9)[4]
    if clen > 4:
        return False
    if at + clen + 8 > len(buf):
        return True
    return at + clen + 8 + struct.unpack_from("<Q", buf, at + clen)[0] > len(buf)


def _frame_problem(buf: bytes, pos: int) -> str:
    """'' if a record header at pos is plausible: a known opcode and a length inside the file;
    'truncated' if the record would end past the end of the file; 'corrupt' otherwise."""
    if pos + 9 > len(buf):
        return "truncated"
    op, length = _HEADER.unpack_from(buf, pos)
    if op not in _KNOWN_OPS:
        return "corrupt"
    if pos + 9 + length > len(buf):
        return "truncated"
    if op == OP_CHUNK and not _chunk_fits(buf, pos, length):
        return "corrupt"
    if op == OP_MESSAGE and length < 22:
        return "corrupt"
    return ""


def _chunk_fits(buf: bytes, pos: int, length: int) -> bool:
    """A Chunk record's own fields agree with its length: a compression name mcap knows, and a
    data length that fills the record exactly."""
    if length < _CHUNK_FIXED.size + 8:
        return False
    _s, _e, _u, _crc, clen = _CHUNK_FIXED.unpack_from(buf, pos + 9)
    at = pos + 9 + _CHUNK_FIXED.size
    if clen > 4 or at + clen + 8 > pos + 9 + length:
        return False
    (dlen,) = struct.unpack_from("<Q", buf, at + clen)
    return buf[at:at + clen] in (b"", b"zstd", b"lz4") and at + clen + 8 + dlen == pos + 9 + length


def _resync(buf: bytes, start: int, chain: int = 3) -> int | None:
    """The first offset from start where `chain` records in a row (or all up to the end of the
    file) have plausible headers (a Chunk's fields agreeing with its length): where the stream
    reads again after damage. None: nowhere."""
    size = len(buf)
    for pos in range(start, size - 8):
        if buf[pos] not in _KNOWN_OPS:
            continue
        at, ok = pos, True
        for _ in range(chain):
            if at == size:
                break
            if _frame_problem(buf, at):
                ok = False
                break
            at += 9 + struct.unpack_from("<Q", buf, at + 1)[0]
        if ok:
            return pos
    return None


# -- sqlite3 ------------------------------------------------------------------------------------
def _salvage_sqlite(db: Path) -> dict:
    """Committed rows of a rosbag2 sqlite3 bag (opening it rolls a hot journal back)."""
    try:
        conn = sqlite3.connect(str(db))
        try:
            topics = {}
            cols = [r[1] for r in conn.execute("PRAGMA table_info(topics)")]
            for row in conn.execute(f"SELECT {', '.join(cols)} FROM topics"):
                t = dict(zip(cols, row, strict=True))
                topics[t["id"]] = t
            definitions = {}
            if conn.execute("SELECT name FROM sqlite_master WHERE type='table' AND "
                            "name='message_definitions'").fetchone():
                for topic_type, encoded in conn.execute(
                        "SELECT topic_type, encoded_message_definition FROM "
                        "message_definitions"):
                    definitions[topic_type] = encoded
            rows = conn.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY id")
            messages = [(int(t), int(ts), bytes(d)) for t, ts, d in rows]
        finally:
            conn.close()
    except sqlite3.Error as exc:
        raise ValueError(f"bag {db.parent}: cannot read {db.name}: {exc}") from None
    return {"messages": messages, "sqlite_topics": topics, "definitions": definitions,
            "lost": {}}


# -- topics -------------------------------------------------------------------------------------
def _merge_topics(doc: dict, salvage: dict, notes: list) -> list[dict]:
    """The recovered bag's topics: RECORDING_FILE's, a missing field (or topic) filled from the
    storage file. Each: name, type, msgdef, type_description_hash, offered_qos_profiles,
    channel_id (the storage's id of it)."""
    from_file = {}
    for ch in salvage.get("channels", {}).values():
        schema = salvage["schemas"].get(ch.schema_id)
        from_file[ch.topic] = {
            "name": ch.topic, "channel_id": ch.id,
            "type": schema.name if schema else None,
            "msgdef": schema.data.decode(errors="replace") if schema else None,
            "type_description_hash": ch.metadata.get("topic_type_hash"),
            "offered_qos_profiles": ch.metadata.get("offered_qos_profiles")}
    definitions = salvage.get("definitions", {})
    for t in salvage.get("sqlite_topics", {}).values():
        from_file[t["name"]] = {
            "name": t["name"], "channel_id": t["id"], "type": t.get("type"),
            "msgdef": definitions.get(t.get("type")),
            "type_description_hash": t.get("type_description_hash"),
            "offered_qos_profiles": t.get("offered_qos_profiles")}
    topics = []
    file_ids = {t["channel_id"]: name for name, t in from_file.items()}
    listed = doc.get("topics")
    if not isinstance(listed, list):
        if "topics" in doc or doc:
            notes.append(f"{RECORDING_FILE} has no topic list: topics from the storage file")
        listed = []
    seen = set()
    for position, entry in enumerate(listed):
        if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
            notes.append(f"{RECORDING_FILE}: a topic without a name, skipped")
            continue
        name = entry["name"]
        if name in seen:
            continue
        seen.add(name)
        filler = from_file.get(name, {})
        topic = {"name": name}
        for key in ("type", "msgdef", "type_description_hash", "channel_id"):
            value = entry.get(key)
            topic[key] = value if value not in (None, "") else filler.get(key)
        topic["offered_qos_profiles"] = _offered(entry, filler)
        if topic["channel_id"] in (None, "") and position + 1 not in file_ids:
            # a sidecar of the writer before (rosbags): its channel ids were 1, 2, ... in the
            # order of its topics; the file's own Channel record of it was lost
            topic["channel_id"] = position + 1
            notes.append(f"topic {name}: no Channel record readable, channel id "
                         f"{position + 1} from its place in {RECORDING_FILE}")
        missing = [k for k in ("type", "channel_id") if topic[k] in (None, "")]
        if missing:
            notes.append(f"{RECORDING_FILE}: topic {name} lacks {', '.join(missing)}"
                         + ("" if filler else " and the storage file has no channel of it"))
            if not topic["type"]:
                continue
        topics.append(topic)
    for name, topic in from_file.items():
        if name not in seen and topic.get("type"):
            topic = dict(topic)
            topic["offered_qos_profiles"] = topic.get("offered_qos_profiles") or ""
            topics.append(topic)
            if listed:
                notes.append(f"topic {name}: from the storage file only")
    return topics


def _offered(entry: dict, filler: dict) -> str:
    text = entry.get("offered_qos_profiles")
    if isinstance(text, str):
        return text
    qos = entry.get("qos")
    if isinstance(qos, list):
        try:
            return dump_qos([qos_profile(**q) for q in qos])
        except (TypeError, KeyError, ValueError):
            pass
    return filler.get("offered_qos_profiles") or ""


# -- the new bag --------------------------------------------------------------------------------
def _rewrite(path: Path, data_file: Path, storage: str, doc: dict, topics: list,
             messages: list, lost: dict) -> dict:
    custom = doc.get("custom_data")
    notes = []
    if not isinstance(custom, dict):
        notes.append(f"{RECORDING_FILE} has no custom_data: the recovered bag has none")
        custom = {}
    try:
        version = int(doc.get("version", METADATA_VERSION))
    except (TypeError, ValueError):
        version = METADATA_VERSION
    work = path.parent / f".{path.name}.recover-{os.getpid()}"
    shutil.rmtree(work, ignore_errors=True)
    try:
        new = work / path.name
        writer = CrashSafeWriter(new, storage, custom_data={str(k): str(v) for k, v in
                                                             custom.items()},
                                 version=version, flush_interval_s=1e9)
        conns = {}
        for t in topics:
            try:
                conns[t["name"]] = writer.add_topic(
                    t["name"], t["type"], msgdef=t.get("msgdef"),
                    type_hash=t.get("type_description_hash"),
                    offered_qos_profiles=t.get("offered_qos_profiles") or "")
            except BagWriteError:
                raise
            except ValueError as exc:  # a type bag.types does not know, and no definition
                notes.append(f"topic {t['name']}: {exc}; its messages are left out")
        dropped = 0
        rows = []
        for topic, timestamp, data in messages:
            conn = conns.get(topic)
            if conn is None:
                dropped += 1
            else:
                rows.append((conn, timestamp, data))
        writer.write_many(rows)
        writer.close()
        if dropped:
            lost["unknown_channel_messages"] = lost.get("unknown_channel_messages", 0) + dropped
        found = len(rows)
        written = _count(new / writer.file.name, storage)
        if written < found:
            raise ValueError(f"bag {path}: the recovered copy holds {written} messages, fewer "
                             f"than the {found} readable in {data_file.name}: nothing changed")
        damaged = any(lost.get(k) for k in ("corrupt_chunks", "corrupt_bytes",
                                             "unknown_channel_messages"))
        kept = None
        if damaged:
            kept_path = path / (data_file.name + DAMAGED_SUFFIX)
            if not kept_path.exists():
                os.link(data_file, kept_path)
            kept = kept_path.name
        for name in (f"{data_file.name}-journal", f"{data_file.name}-wal",
                     f"{data_file.name}-shm"):
            (path / name).unlink(missing_ok=True)
        target = path / writer.file.name
        os.replace(new / writer.file.name, target)
        os.replace(new / "metadata.yaml", path / "metadata.yaml")
        (path / RECORDING_FILE).unlink()
        if data_file != target:
            data_file.unlink(missing_ok=True)
        fsync_path(path)
    except BagWriteError as exc:
        raise ValueError(f"bag {path}: recover failed writing the recovered copy beside it: "
                         f"{exc.reason}; nothing changed") from None
    except OSError as exc:
        raise ValueError(f"bag {path}: recover failed: {disk_problem(path, exc)}; "
                         f"nothing changed") from None
    finally:
        shutil.rmtree(work, ignore_errors=True)
    counts = dict.fromkeys(conns, 0)
    for conn, _t, _d in rows:
        counts[conn.topic] += 1
    lost_channels = lost.pop("lost_channels", {})
    by_channel = {t.get("channel_id"): t["name"] for t in topics}
    lost["by_topic"] = {by_channel.get(c, f"channel {c}"): n for c, n in lost_channels.items()}
    return {"status": "recovered", "messages": found, "topics": counts, "lost": lost,
            "kept": kept, "notes": notes}


def _count(file: Path, storage: str) -> int:
    """Messages in the recovered storage file, read back by an independent reader."""
    if storage == "mcap":
        from mcap.reader import make_reader

        with open(file, "rb") as f:
            return sum(1 for _ in make_reader(f).iter_messages(log_time_order=False))
    conn = sqlite3.connect(str(file))
    try:
        return conn.execute("SELECT COUNT(*) FROM messages").fetchone()[0]
    finally:
        conn.close()
