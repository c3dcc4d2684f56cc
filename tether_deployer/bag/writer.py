"""A rosbag2 writer (rosbags) that survives a crash: its data reaches the disk every flush interval.

rosbags writes a complete bag only on close(): the MCAP writer keeps its chunk (1 MiB) in memory
and writes the summary and footer at the end; the sqlite3 writer runs one transaction committed at
close. A recorder killed with SIGKILL before close would lose everything. CrashSafeWriter keeps one
rosbags Writer open for the whole recording and, every flush_interval_s (checked on every write
and, from the recorder node, on a timer):
  mcap:    closes the pending chunk (a complete MCAP Chunk record with its MessageIndex records),
           flushes the file and fsyncs it;
  sqlite3: commits the transaction (sqlite fsyncs its journal and the database on commit).
So at most the last flush interval (plus what was in flight) is lost. While recording, the bag
folder holds RECORDING_FILE (a YAML copy of everything metadata.yaml will need: topics, types,
hashes, definitions, QoS, custom data); close() writes metadata.yaml and removes it. A bag with
RECORDING_FILE and no metadata.yaml was not closed: bag.recover.recover() completes it.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import yaml

from .types import definition

RECORDING_FILE = "recording_in_progress.yaml"
METADATA_VERSION = 8  # the newest version Humble and Iron parse; Jazzy and later read it too
STORAGES = ("mcap", "sqlite3")
_INFINITE = {"sec": 9223372036, "nsec": 854775807}


def qos_profile(reliability: str = "reliable", durability: str = "volatile",
                history: str = "keep_last", depth: int = 10):
    """A rosbags Qos (the publisher's offered profile, stored as offered_qos_profiles)."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    inf = QosTime(_INFINITE["sec"], _INFINITE["nsec"])
    return Qos(QosHistory[history.upper()], int(depth), QosReliability[reliability.upper()],
               QosDurability[durability.upper()], inf, inf, QosLiveliness.AUTOMATIC, inf, False)


def _qos_dict(q) -> dict:
    return {"reliability": q.reliability.name.lower(), "durability": q.durability.name.lower(),
            "history": q.history.name.lower(), "depth": q.depth}


class CrashSafeWriter:
    """Writes raw CDR messages into a new rosbag2 bag folder; see the module docstring.

    path: the bag folder (must not exist, or be empty). storage: 'mcap' (default) or 'sqlite3'.
    custom_data: str -> str, stored in metadata.yaml's custom_data.
    """

    def __init__(self, path: str | Path, storage: str = "mcap", *, flush_interval_s: float = 0.5,
                 custom_data: dict[str, str] | None = None, version: int = METADATA_VERSION):
        from rosbags.rosbag2 import StoragePlugin, Writer

        if storage not in STORAGES:
            raise ValueError(f"storage must be one of {', '.join(STORAGES)}, got {storage!r}")
        self.path = Path(path)
        if self.path.exists():
            if not self.path.is_dir() or any(self.path.iterdir()):
                raise ValueError(f"bag {self.path}: exists already (not overwriting)")
            self.path.rmdir()
        self.storage = storage
        self.version = version
        self.flush_interval_s = float(flush_interval_s)
        self.custom_data = dict(custom_data or {})
        self._writer = Writer(self.path, version=version,
                              storage_plugin=StoragePlugin[storage.upper()])
        for key, value in self.custom_data.items():
            self._writer.set_custom_data(key, str(value))
        self._writer.open()
        self._topics: list[dict] = []
        self.counts: dict[str, int] = {}
        self.flushes = 0
        self._next_flush = time.monotonic() + self.flush_interval_s
        self._closed = False
        self._write_sidecar()

    # -- setup ------------------------------------------------------------------------------
    def add_topic(self, topic: str, msgtype: str, qos=None):
        """Register a topic; returns the connection to pass to write(). qos: a rosbags Qos."""
        msgdef, digest = definition(msgtype)
        profiles = [qos] if qos is not None else []
        conn = self._writer.add_connection(topic, msgtype, msgdef=msgdef, rihs01=digest,
                                           offered_qos_profiles=profiles)
        self._topics.append({"name": topic, "type": msgtype, "type_description_hash": digest,
                             "qos": [_qos_dict(q) for q in profiles], "msgdef": msgdef})
        self.counts[topic] = 0
        self._write_sidecar()
        return conn

    def _write_sidecar(self) -> None:
        doc = {"storage": self.storage, "version": self.version,
               "custom_data": self.custom_data, "topics": self._topics}
        tmp = self.path / (RECORDING_FILE + ".tmp")
        with open(tmp, "w") as f:
            yaml.safe_dump(doc, f, sort_keys=False)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path / RECORDING_FILE)
        _fsync_dir(self.path)

    # -- writing ----------------------------------------------------------------------------
    def write(self, conn, timestamp_ns: int, data: bytes) -> None:
        """Write one serialized (CDR) message; flushes when the interval has passed."""
        self._writer.write(conn, timestamp_ns, data)
        self.counts[conn.topic] += 1
        if time.monotonic() >= self._next_flush:
            self.flush()

    def flush(self) -> None:
        """Make everything written so far durable (see the module docstring)."""
        if self._closed:
            return
        storage = self._writer.storage
        if self.storage == "mcap":
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()
            os.fsync(storage.bio.fileno())
        else:
            storage.conn.commit()
        self.flushes += 1
        self._next_flush = time.monotonic() + self.flush_interval_s

    def close(self) -> None:
        """Finish the bag: storage summary, metadata.yaml; the in-progress file is removed."""
        if self._closed:
            return
        self._writer.close()
        self._closed = True
        (self.path / RECORDING_FILE).unlink(missing_ok=True)
        _fsync_dir(self.path)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
