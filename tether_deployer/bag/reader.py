"""Reading a rosbag2 bag (any storage rosbags reads: mcap, sqlite3), with one-line errors.

Every failure (no such folder, not a bag, an unclosed bag, a corrupt file) raises ValueError
with a message naming the bag, which the command line turns into one line and exit status 2.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import yaml

from .types import deserialize
from .writer import RECORDING_FILE


def check_bag_path(path: str | Path) -> Path:
    path = Path(path)
    if not path.exists():
        raise ValueError(f"bag {path}: no such file or folder")
    if path.is_dir() and not (path / "metadata.yaml").exists():
        if (path / RECORDING_FILE).exists():
            raise ValueError(f"bag {path}: not closed (the recorder was stopped or crashed); "
                             f"complete it with `tether-deployer bag recover {path}`")
        raise ValueError(f"bag {path}: no metadata.yaml, not a rosbag2 bag")
    return path


class Bag:
    """An open bag: topics {name: (type, count)}, duration, and the messages in time order."""

    def __init__(self, path: str | Path):
        from rosbags.rosbag2 import Reader

        self.path = check_bag_path(path)
        try:
            self._reader = Reader(self.path)
            self._reader.open()
        except Exception as exc:  # noqa: BLE001 - rosbags raises several kinds
            raise ValueError(f"bag {self.path}: cannot read it: {_one_line(exc)}") from None
        r = self._reader
        try:
            info = yaml.safe_load((self.path / "metadata.yaml").read_text())
            info = info["rosbag2_bagfile_information"]
        except Exception as exc:  # noqa: BLE001
            raise ValueError(f"bag {self.path}: bad metadata.yaml: {_one_line(exc)}") from None
        self.topics = {name: (t.msgtype, t.msgcount) for name, t in r.topics.items()}
        self.message_count = r.message_count
        self.start_ns = r.start_time if r.message_count else 0
        self.end_ns = r.end_time if r.message_count else 0
        self.storage = info.get("storage_identifier", "")
        self.version = info.get("version")
        self.custom_data = info.get("custom_data") or {}
        self.hashes = {t["topic_metadata"]["name"]: t["topic_metadata"].get(
            "type_description_hash", "") for t in info.get("topics_with_message_count", [])}

    def connections(self, topics=None):
        return [c for c in self._reader.connections if topics is None or c.topic in topics]

    def raw(self, topics=None) -> Iterator[tuple[str, str, int, bytes]]:
        """(topic, type, bag timestamp [ns], CDR bytes) in timestamp order."""
        conns = self.connections(topics)
        if not conns:
            return
        try:
            for conn, timestamp, data in self._reader.messages(connections=conns):
                yield conn.topic, conn.msgtype, timestamp, bytes(data)
        except Exception as exc:  # noqa: BLE001
            raise ValueError(f"bag {self.path}: cannot read its messages: "
                             f"{_one_line(exc)}") from None

    def messages(self, topics=None) -> Iterator[tuple[str, int, object]]:
        """(topic, bag timestamp [ns], message) with rosbags' (ROS-free) message objects."""
        for topic, msgtype, timestamp, data in self.raw(topics):
            try:
                msg = deserialize(data, msgtype)
            except Exception as exc:  # noqa: BLE001
                raise ValueError(f"bag {self.path}: cannot decode a {msgtype} message on "
                                 f"{topic}: {_one_line(exc)}") from None
            yield topic, timestamp, msg

    def close(self) -> None:
        self._reader.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return " ".join(text.split())
