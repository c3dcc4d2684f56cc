"""A rosbag2 writer that survives a crash or a full disk: its data reaches the disk every flush.

The bag is what Jazzy's own recorder (`ros2 bag record`, rosbag2_storage_mcap / _sqlite3) writes:
  mcap:    the `mcap` library's Writer (public API): profile "ros2", a Metadata record "rosbag2"
           {ROS_DISTRO: jazzy}, schemas encoding "ros2msg" named like the type, channels "cdr"
           with the metadata offered_qos_profiles (metadata version 8's YAML string) and
           topic_type_hash (RIHS01), messages with sequence 0 and publish_time = log_time,
           uncompressed chunks (Jazzy's default); chunk CRCs are kept (Jazzy leaves them out)
           so that `bag recover` can tell a damaged chunk. No empty chunk is written.
  sqlite3: Python's sqlite3, rosbag2's schema version 4 (topics with type_description_hash,
           message_definitions), ros_distro jazzy, the metadata table filled at close.
metadata.yaml is version 8 (METADATA_VERSION: the newest Humble and Iron parse) with
ros_distro "jazzy", written by close().

Messages must be written in timestamp order (TimeOrder puts a recorder's drains in order): the
MCAP file's messages are then in log-time order, chunk after chunk, as `mcap doctor
--strict-message-order` requires. flush() (every flush_interval_s: the recorder calls it)
  mcap:    ends the chunk in progress (the mcap Writer's public flush: a complete Chunk record and
           its MessageIndex records) and fsyncs the file;
  sqlite3: commits the transaction (sqlite fsyncs it).
So a killed recorder loses at most the last flush interval. The storage file is written through
an unbuffered file (open_file: a seam for tests): nothing is held back in a buffer.

While recording, the bag folder holds RECORDING_FILE (storage, data file, pid, custom data and
every topic: type, hash, definition, QoS, MCAP channel id), and the writer holds an exclusive
flock on the storage file, which the kernel drops when the process dies: `bag recover` refuses a
bag whose lock is held (it is still being written). close() writes the summary and
metadata.yaml, then removes RECORDING_FILE. A write that fails (a full disk: ENOSPC) stops the
writer: the file handles are closed without a summary, the lock is released, RECORDING_FILE
stays, and BagWriteError (a ValueError) says in one line which disk and which bag; what was
flushed before can be completed with `tether-deployer bag recover`.
"""

from __future__ import annotations

import errno
import fcntl
import os
import shutil
import sqlite3
import time
from bisect import bisect_right
from operator import itemgetter
from pathlib import Path

import yaml

from .types import definition

RECORDING_FILE = "recording_in_progress.yaml"
METADATA_VERSION = 8  # the newest version Humble and Iron parse; Jazzy and later read it too
STORAGES = ("mcap", "sqlite3")
SUFFIXES = {"mcap": ".mcap", "sqlite3": ".db3"}
ROS_DISTRO = "jazzy"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
CHUNK_SIZE = 768 * 1024  # the MCAP C++ writer's default, as Jazzy writes
_INFINITE = {"sec": 9223372036, "nsec": 854775807}
# rosbag2's (rmw's) enum values, as metadata version 8 stores them
_HISTORY = {"system_default": 0, "keep_last": 1, "keep_all": 2}
_RELIABILITY = {"system_default": 0, "reliable": 1, "best_effort": 2}
_DURABILITY = {"system_default": 0, "transient_local": 1, "volatile": 2}
_LIVELINESS_AUTOMATIC = 1


class BagWriteError(ValueError):
    """Writing the bag failed (e.g. the disk is full); the message is one line naming the disk
    and the bag. What was flushed before stays on disk, recoverable. reason: what failed and on
    which filesystem, without the bag."""

    def __init__(self, message: str, reason: str = ""):
        super().__init__(message)
        self.reason = reason or message


def qos_profile(reliability: str = "reliable", durability: str = "volatile",
                history: str = "keep_last", depth: int = 10) -> dict:
    """A publisher's offered QoS profile as rosbag2 stores it (metadata version 8)."""
    return {"history": _HISTORY[history], "depth": int(depth),
            "reliability": _RELIABILITY[reliability], "durability": _DURABILITY[durability],
            "deadline": dict(_INFINITE), "lifespan": dict(_INFINITE),
            "liveliness": _LIVELINESS_AUTOMATIC, "liveliness_lease_duration": dict(_INFINITE),
            "avoid_ros_namespace_conventions": False}


def dump_qos(profiles: list[dict]) -> str:
    """offered_qos_profiles as metadata version 8 (and the MCAP channel metadata) hold it: a
    YAML list in a string; empty when there is none."""
    return yaml.safe_dump(list(profiles), sort_keys=False).strip() if profiles else ""


def _short_qos(q: dict) -> dict:
    names = {v: k for k, v in _RELIABILITY.items()}, {v: k for k, v in _DURABILITY.items()}, \
        {v: k for k, v in _HISTORY.items()}
    return {"reliability": names[0].get(q["reliability"], "reliable"),
            "durability": names[1].get(q["durability"], "volatile"),
            "history": names[2].get(q["history"], "keep_last"), "depth": q["depth"]}


class TimeOrder:
    """Puts messages taken from several queues into timestamp order for the writer.

    A drain takes each subscription's queue in turn, so its messages interleave out of order, and
    a message stamped (received) just before the drain may be taken by the next one. add() what a
    drain took, then release(watermark_ns) gives, sorted, every message stamped before the
    watermark (the time the drain started, less a margin): everything stamped earlier was in the
    queues then. The rest waits for the next drain. A message stamped before what was already
    released (a clock step) is released with the last released timestamp (counted in `late`), so
    the bag stays in order. Items are (connection, timestamp_ns, bytes).
    """

    def __init__(self):
        self.pending: list = []
        self.last_ns = 0
        self.late = 0

    def add(self, items) -> None:
        self.pending.extend(items)

    def release(self, watermark_ns: int | None = None) -> list:
        pending = self.pending
        if not pending:
            return []
        pending.sort(key=itemgetter(1))  # stable: one topic's messages keep their order
        cut = len(pending) if watermark_ns is None else bisect_right(
            pending, watermark_ns, key=itemgetter(1))
        out, self.pending = pending[:cut], pending[cut:]
        if out and out[0][1] < self.last_ns:
            last = self.last_ns
            fixed = []
            for conn, t, data in out:
                if t < last:
                    self.late += 1
                    t = last
                last = t
                fixed.append((conn, t, data))
            out = fixed
        if out:
            self.last_ns = out[-1][1]
        return out


class DurableFile:
    """An unbuffered binary file for the MCAP writer (write, tell, flush, fileno, close): every
    write goes to the kernel at once, so a failed write (ENOSPC) leaves nothing in a buffer to
    be written later behind the recorder's back."""

    def __init__(self, path: str | Path):
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._pos = 0

    def write(self, data) -> int:
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            self._pos += n
            view = view[n:]
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        pass

    def fileno(self) -> int:
        return self._fd

    def close(self) -> None:
        if self._fd >= 0:
            fd, self._fd = self._fd, -1
            os.close(fd)


class _McapStorage:
    def __init__(self, file: Path, open_file, ros_distro: str, records: dict):
        from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

        self.file = open_file(file)
        self.writer = Writer(self.file, chunk_size=CHUNK_SIZE, compression=CompressionType.NONE)
        self.writer.start(profile="ros2", library=f"tether_deployer; {LIBRARY_IDENTIFIER}")
        self.writer.add_metadata("rosbag2", {"ROS_DISTRO": ros_distro})
        for name, values in records.items():
            self.writer.add_metadata(name, values)
        self.schemas: dict[str, int] = {}

    def fileno(self) -> int:
        return self.file.fileno()

    def add_topic(self, topic, msgtype, msgdef, digest, offered) -> int:
        schema = self.schemas.get(msgtype)
        if schema is None:
            schema = self.writer.register_schema(msgtype, SCHEMA_ENCODING, msgdef.encode())
            self.schemas[msgtype] = schema
        return self.writer.register_channel(topic, MESSAGE_ENCODING, schema, {
            "offered_qos_profiles": offered, "topic_type_hash": digest})

    def write_many(self, items) -> None:
        add = self.writer.add_message
        for channel, t, data in items:
            add(channel, t, data, t, 0)

    def flush(self) -> None:
        self.writer.flush()
        os.fsync(self.file.fileno())

    def close(self, _metadata_text: str) -> None:
        self.writer.finish()
        os.fsync(self.file.fileno())
        self.file.close()

    def abort(self) -> None:
        self.file.close()


class _SqliteStorage:
    SCHEMA = """
    CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
    CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL,
                          metadata TEXT NOT NULL);
    CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                        serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL,
                        type_description_hash TEXT NOT NULL);
    CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL,
                                     encoding TEXT NOT NULL,
                                     encoded_message_definition TEXT NOT NULL,
                                     type_description_hash TEXT NOT NULL);
    CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
                          timestamp INTEGER NOT NULL, data BLOB NOT NULL);
    CREATE INDEX timestamp_idx ON messages (timestamp ASC);
    """

    def __init__(self, file: Path, version: int, ros_distro: str):
        if file.exists():
            raise ValueError(f"{file} exists already")
        self.version = version
        self.conn = sqlite3.connect(str(file))
        self.conn.executescript(self.SCHEMA)
        self.conn.execute("INSERT INTO schema(schema_version, ros_distro) VALUES (4, ?)",
                          (ros_distro,))
        self.conn.commit()
        self._fd = os.open(file, os.O_RDONLY)  # for the lock (sqlite's own locks are fcntl's)
        self.definitions: set[str] = set()
        self.next_id = 1

    def fileno(self) -> int:
        return self._fd

    def add_topic(self, topic, msgtype, msgdef, digest, offered) -> int:
        if msgtype not in self.definitions:
            self.definitions.add(msgtype)
            self.conn.execute(
                "INSERT INTO message_definitions (topic_type, encoding, "
                "encoded_message_definition, type_description_hash) VALUES (?, ?, ?, ?)",
                (msgtype, SCHEMA_ENCODING, msgdef, digest))
        tid, self.next_id = self.next_id, self.next_id + 1
        self.conn.execute("INSERT INTO topics VALUES (?, ?, ?, ?, ?, ?)",
                          (tid, topic, msgtype, MESSAGE_ENCODING, offered, digest))
        return tid

    def write_many(self, items) -> None:
        self.conn.executemany("INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)",
                              items)

    def flush(self) -> None:
        self.conn.commit()

    def close(self, metadata_text: str) -> None:
        self.conn.execute("INSERT INTO metadata(metadata_version, metadata) VALUES (?, ?)",
                          (self.version, metadata_text))
        self.conn.commit()
        self.conn.close()
        self._close_fd()

    def abort(self) -> None:
        try:
            self.conn.rollback()
        except sqlite3.Error:
            pass
        finally:
            try:
                self.conn.close()
            finally:
                self._close_fd()

    def _close_fd(self) -> None:
        if self._fd >= 0:
            fd, self._fd = self._fd, -1
            os.close(fd)


class _Connection:
    """What write() takes: the storage's channel (mcap) or topic id (sqlite3), and the topic."""

    __slots__ = ("id", "topic")

    def __init__(self, cid: int, topic: str):
        self.id, self.topic = cid, topic

    def __repr__(self):
        return f"Connection({self.id}, {self.topic!r})"


class CrashSafeWriter:
    """Writes raw CDR messages into a new rosbag2 bag folder; see the module docstring.

    path: the bag folder (must not exist, or be empty). storage: 'mcap' (default) or 'sqlite3'.
    custom_data: str -> str, stored in metadata.yaml's custom_data. mcap_metadata: {name:
    {str: str}}, MCAP only: more Metadata records, written at the start (sqlite3 has none).
    open_file(path) -> a binary file object (write, tell, flush, fileno, close) for the MCAP
    file: default DurableFile.
    """

    def __init__(self, path: str | Path, storage: str = "mcap", *, flush_interval_s: float = 0.5,
                 custom_data: dict[str, str] | None = None, version: int = METADATA_VERSION,
                 ros_distro: str = ROS_DISTRO, open_file=DurableFile,
                 mcap_metadata: dict[str, dict[str, str]] | None = None):
        if storage not in STORAGES:
            raise ValueError(f"storage must be one of {', '.join(STORAGES)}, got {storage!r}")
        self.path = Path(path)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise ValueError(f"bag {self.path}: exists already (not overwriting)")
        self.storage = storage
        self.version = int(version)
        self.ros_distro = ros_distro
        self.flush_interval_s = float(flush_interval_s)
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self.file = self.path / f"{self.path.name}{SUFFIXES[storage]}"
        self.counts: dict[str, int] = {}
        self.flushes = 0
        self.failed: str | None = None  # the one-line error once a write failed
        self.failure_reason = ""
        self._topics: list[dict] = []
        self._span = [None, None]  # first and last timestamp written
        self._closed = False
        self._store = None
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            if storage == "mcap":
                records = {str(n): {str(k): str(v) for k, v in r.items()}
                           for n, r in (mcap_metadata or {}).items()}
                self._store = _McapStorage(self.file, open_file, ros_distro, records)
            else:
                self._store = _SqliteStorage(self.file, self.version, ros_distro)
            try:
                fcntl.flock(self._store.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                raise ValueError(f"bag {self.path}: its storage file is locked by another "
                                 f"process") from None
            self._write_sidecar()
        except (OSError, sqlite3.Error) as exc:
            self._fail(exc)
        self._next_flush = time.monotonic() + self.flush_interval_s

    # -- setup ------------------------------------------------------------------------------
    def add_topic(self, topic: str, msgtype: str, qos: dict | None = None, *,
                  msgdef: str | None = None, type_hash: str | None = None,
                  offered_qos_profiles: str | None = None) -> _Connection:
        """Register a topic; returns the connection to pass to write(). qos: a qos_profile()
        dict (the publisher's offered profile). msgdef, type_hash: the definition and RIHS01
        hash (default: from bag.types); offered_qos_profiles: the stored string, instead of
        qos (recover copies it)."""
        self._check_open()
        if msgdef is None or type_hash is None:
            known_def, known_hash = definition(msgtype)
            msgdef = known_def if msgdef is None else msgdef
            type_hash = known_hash if type_hash is None else type_hash
        profiles = [qos] if qos is not None else []
        offered = dump_qos(profiles) if offered_qos_profiles is None else offered_qos_profiles
        try:
            cid = self._store.add_topic(topic, msgtype, msgdef, type_hash, offered)
            conn = _Connection(cid, topic)
            self._topics.append({"name": topic, "type": msgtype, "type_description_hash": type_hash,
                                 "qos": [_short_qos(q) for q in profiles],
                                 "offered_qos_profiles": offered, "channel_id": cid,
                                 "msgdef": msgdef})
            self.counts[topic] = 0
            self._write_sidecar()
        except (OSError, sqlite3.Error) as exc:
            self._fail(exc)
        return conn

    def _write_sidecar(self) -> None:
        doc = {"storage": self.storage, "version": self.version, "ros_distro": self.ros_distro,
               "file": self.file.name, "pid": os.getpid(), "custom_data": self.custom_data,
               "topics": self._topics}
        tmp = self.path / (RECORDING_FILE + ".tmp")
        try:
            with open(tmp, "w") as f:
                yaml.safe_dump(doc, f, sort_keys=False)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.path / RECORDING_FILE)
        finally:
            tmp.unlink(missing_ok=True)
        fsync_path(self.path)

    # -- writing ----------------------------------------------------------------------------
    def write(self, conn: _Connection, timestamp_ns: int, data: bytes) -> None:
        """Write one serialized (CDR) message (in timestamp order); flushes when the interval
        has passed."""
        self.write_many([(conn, timestamp_ns, data)])

    def write_many(self, items) -> None:
        """Write (connection, timestamp_ns, bytes) items, in timestamp order."""
        self._check_open()
        if not items:
            return
        counts = self.counts
        rows = []
        for conn, t, data in items:
            counts[conn.topic] += 1
            rows.append((conn.id, t, data))
        if self._span[0] is None:
            self._span[0] = rows[0][1]
        self._span[1] = rows[-1][1]
        try:
            self._store.write_many(rows)
        except (OSError, sqlite3.Error) as exc:
            self._fail(exc)
        if time.monotonic() >= self._next_flush:
            self.flush()

    def flush(self) -> None:
        """Make everything written so far durable (see the module docstring)."""
        if self._closed or self.failed:
            return
        try:
            self._store.flush()
        except (OSError, sqlite3.Error) as exc:
            self._fail(exc)
        self.flushes += 1
        self._next_flush = time.monotonic() + self.flush_interval_s

    def close(self) -> None:
        """Finish the bag: storage summary, metadata.yaml; the in-progress file is removed.
        After a failed write it does nothing (the bag is left for `bag recover`)."""
        if self._closed or self.failed:
            return
        try:
            self._store.close(yaml.safe_dump(self.metadata()["rosbag2_bagfile_information"],
                                             sort_keys=False).strip())
            self._closed = True
            tmp = self.path / "metadata.yaml.tmp"
            with open(tmp, "w") as f:
                yaml.safe_dump(self.metadata(), f, sort_keys=False)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.path / "metadata.yaml")
            (self.path / RECORDING_FILE).unlink(missing_ok=True)
            fsync_path(self.path)
        except (OSError, sqlite3.Error) as exc:
            (self.path / "metadata.yaml.tmp").unlink(missing_ok=True)
            self._closed = False
            self._fail(exc)

    def abort(self) -> None:
        """Stop without a summary (the bag is left for `bag recover`)."""
        if not self._closed and self._store is not None:
            self._closed = True
            try:
                self._store.abort()
            except (OSError, sqlite3.Error):
                pass

    def metadata(self) -> dict:
        """metadata.yaml's content (version 8) for what was written."""
        start, end = self._span
        start = start or 0
        duration = max(0, (end or 0) - start)
        count = sum(self.counts.values())
        return {"rosbag2_bagfile_information": {
            "version": self.version,
            "storage_identifier": self.storage,
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t["name"], "type": t["type"],
                                    "serialization_format": MESSAGE_ENCODING,
                                    "offered_qos_profiles": t["offered_qos_profiles"],
                                    "type_description_hash": t["type_description_hash"]},
                 "message_count": self.counts[t["name"]]} for t in self._topics],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.file.name],
            "files": [{"path": self.file.name,
                       "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": count}],
            "custom_data": dict(self.custom_data),
            "ros_distro": self.ros_distro,
        }}

    def _check_open(self) -> None:
        if self.failed:
            raise BagWriteError(self.failed, self.failure_reason)
        if self._closed:
            raise ValueError(f"bag {self.path}: closed")

    def _fail(self, exc: BaseException):
        self.failure_reason = disk_problem(self.path, exc)
        self.failed = (f"bag {self.path}: recording stopped: {self.failure_reason}; what was "
                       f"flushed before is kept: free some space, then `tether-deployer bag "
                       f"recover {self.path}`")
        self.abort()
        raise BagWriteError(self.failed, self.failure_reason) from None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if exc[0] is None:
            self.close()
        else:
            self.abort()
        return False


def disk_problem(path: Path, exc: BaseException) -> str:
    """What failed, and on which disk: 'no space left on the disk (filesystem /mnt, 0 bytes
    free)'."""
    full = (isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)) or (
        isinstance(exc, sqlite3.Error) and "full" in str(exc))
    if full:
        reason = "no space left on the disk"
    elif isinstance(exc, OSError) and exc.strerror:
        reason = exc.strerror[0].lower() + exc.strerror[1:]
    else:
        reason = " ".join(str(exc).split()) or type(exc).__name__
    mount = mount_point(path)
    try:
        free = f", {shutil.disk_usage(mount).free} bytes free"
    except OSError:
        free = ""
    return f"{reason} (filesystem {mount}{free})"


def mount_point(path: Path) -> str:
    p = Path(os.path.abspath(path))
    while not p.exists() and p != p.parent:
        p = p.parent
    while not os.path.ismount(p) and p != p.parent:
        p = p.parent
    return str(p)


def fsync_path(path: Path) -> None:
    """fsync a file or a folder (a folder: its entries, after a rename or an unlink)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
