"""`tether-deployer bag recover DIR`: complete a bag whose recorder did not close it.

CrashSafeWriter (bag.writer) leaves, at any moment, a storage file whose data up to the last
flush is on disk, and RECORDING_FILE with the topics, types, hashes, definitions and QoS. recover
reads every message that reached the disk (mcap: every complete Chunk record, parsed as a stream,
the missing summary and footer are not needed; sqlite3: every committed row, sqlite rolls back
the unfinished transaction) and writes the bag again with rosbags, complete: storage summary and
metadata.yaml. The new storage file replaces the old one in the same folder.
"""

from __future__ import annotations

import os
import shutil
import sqlite3
import struct
from pathlib import Path

import yaml

from .writer import RECORDING_FILE, CrashSafeWriter, qos_profile

MCAP_MAGIC = b"\x89MCAP0\r\n"
OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x03, 0x04, 0x05, 0x06


def recover(path: str | Path) -> dict:
    """Complete the unclosed bag at path; returns {'status', 'messages', 'topics': {name: n}}.

    status 'complete' (nothing to do: the bag was closed) or 'recovered'. ValueError (naming the
    bag) when it cannot be done.
    """
    from .reader import Bag

    path = Path(path)
    if not path.is_dir():
        raise ValueError(f"bag {path}: no such bag folder")
    sidecar = path / RECORDING_FILE
    if not sidecar.exists():
        with Bag(path) as bag:  # closed already (or not ours): it must read
            return {"status": "complete", "messages": bag.message_count,
                    "topics": {k: v[1] for k, v in bag.topics.items()}}
    try:
        doc = yaml.safe_load(sidecar.read_text())
        storage = doc["storage"]
        topics = doc["topics"]
    except Exception as exc:  # noqa: BLE001
        raise ValueError(f"bag {path}: unreadable {RECORDING_FILE}: {exc}") from None
    suffix = {"mcap": ".mcap", "sqlite3": ".db3"}.get(storage)
    if suffix is None:
        raise ValueError(f"bag {path}: unknown storage {storage!r}")
    data_file = path / f"{path.name}{suffix}"
    if not data_file.exists():
        raise ValueError(f"bag {path}: storage file {data_file.name} is missing")
    messages = _salvage_mcap(data_file) if storage == "mcap" else _salvage_sqlite(data_file)
    messages.sort(key=lambda m: m[1])

    work = path.parent / f".{path.name}.recover-{os.getpid()}"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir()
    try:
        new = work / path.name
        writer = CrashSafeWriter(new, storage, custom_data=doc.get("custom_data") or {},
                                 version=int(doc.get("version", 8)), flush_interval_s=1e9)
        conns = {}
        for t in topics:
            qos = [qos_profile(**q) for q in t.get("qos") or []]
            conns[t["name"]] = writer.add_topic(t["name"], t["type"], qos[0] if qos else None)
        counts = dict.fromkeys(conns, 0)
        for topic, timestamp, data in messages:
            if topic in conns:
                writer.write(conns[topic], timestamp, data)
                counts[topic] += 1
        writer.close()
        for name in (f"{data_file.name}-journal", f"{data_file.name}-wal"):
            (path / name).unlink(missing_ok=True)
        os.replace(new / data_file.name, data_file)
        os.replace(new / "metadata.yaml", path / "metadata.yaml")
        sidecar.unlink()
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return {"status": "recovered", "messages": sum(counts.values()), "topics": counts}


def _salvage_sqlite(db: Path) -> list[tuple[str, int, bytes]]:
    """Committed rows of a rosbags sqlite3 bag (opening read-write rolls back a hot journal)."""
    try:
        conn = sqlite3.connect(str(db))
        try:
            topics = dict(conn.execute("SELECT id, name FROM topics"))
            rows = conn.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY id")
            return [(topics[t], int(ts), bytes(d)) for t, ts, d in rows if t in topics]
        finally:
            conn.close()
    except sqlite3.Error as exc:
        raise ValueError(f"bag {db.parent}: cannot read {db.name}: {exc}") from None


def _salvage_mcap(file: Path) -> list[tuple[str, int, bytes]]:
    """Messages of every complete record of an MCAP file, read as a stream (no summary needed).

    Stops at the first truncated record (the one being written when the recorder died).
    """
    buf = file.read_bytes()
    if not buf.startswith(MCAP_MAGIC):
        raise ValueError(f"bag {file.parent}: {file.name} is not an MCAP file")
    channels: dict[int, str] = {}
    out: list[tuple[str, int, bytes]] = []
    _records(memoryview(buf), len(MCAP_MAGIC), channels, out, top=True)
    return out


def _records(buf: memoryview, pos: int, channels: dict, out: list, top: bool) -> None:
    end = len(buf)
    while pos + 9 <= end:
        op = buf[pos]
        (length,) = struct.unpack_from("<Q", buf, pos + 1)
        body = pos + 9
        if body + length > end:
            return  # truncated record: the recorder died while writing it
        rec = buf[body:body + length]
        pos = body + length
        if op == OP_CHANNEL:
            cid, _schema = struct.unpack_from("<HH", rec, 0)
            (n,) = struct.unpack_from("<I", rec, 4)
            channels[cid] = bytes(rec[8:8 + n]).decode()
        elif op == OP_MESSAGE:
            cid, _seq, log_time, _pub = struct.unpack_from("<HIQQ", rec, 0)
            if cid in channels:
                out.append((channels[cid], log_time, bytes(rec[22:])))
        elif op == OP_CHUNK and top:
            (n,) = struct.unpack_from("<I", rec, 28)
            compression = bytes(rec[32:32 + n]).decode()
            (size,) = struct.unpack_from("<Q", rec, 32 + n)
            data = rec[40 + n:40 + n + size]
            if compression == "zstd":
                from rosbags.rosbag2.storage_mcap import zstd  # what rosbags itself uses

                data = memoryview(zstd.decompress(bytes(data)))
            elif compression:
                raise ValueError(f"unsupported MCAP chunk compression {compression!r}")
            _records(data, 0, channels, out, top=False)
