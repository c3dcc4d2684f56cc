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
            info = _metadata(self.path / "metadata.yaml")
        except Exception as exc:  # noqa: BLE001
            r.close()
            raise ValueError(f"bag {self.path}: bad metadata.yaml: {_one_line(exc)}") from None
        self.topics = {name: (t.msgtype, t.msgcount) for name, t in r.topics.items()}
        self.message_count = r.message_count
        self.start_ns = r.start_time if r.message_count else 0
        self.end_ns = r.end_time if r.message_count else 0
        self.storage = info.get("storage_identifier", "")
        self.version = info.get("version")
        self.ros_distro = info.get("ros_distro", "")
        self.custom_data = info["custom_data"]
        self.hashes = info["hashes"]

    def mcap_metadata(self, name: str) -> dict[str, str]:
        """The MCAP Metadata record `name` of the bag's .mcap files ({} if none, or not MCAP),
        read with the `mcap` library (its summary, else a scan of the file)."""
        from mcap.reader import make_reader

        for file in sorted(self.path.glob("*.mcap")):
            try:
                with open(file, "rb") as f:
                    for record in make_reader(f).iter_metadata():
                        if record.name == name:
                            return dict(record.metadata)
            except Exception as exc:  # noqa: BLE001 - the mcap library raises several kinds
                raise ValueError(f"bag {self.path}: cannot read {file.name}'s metadata: "
                                 f"{_one_line(exc)}") from None
        return {}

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


def _metadata(path: Path) -> dict:
    """rosbag2_bagfile_information of metadata.yaml, with custom_data checked to be a mapping
    of strings (rosbag2's own type) and 'hashes' {topic: type_description_hash}."""
    doc = yaml.safe_load(path.read_text())
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise ValueError("no rosbag2_bagfile_information mapping")
    custom = info.get("custom_data")
    if custom is None:
        custom = {}
    if not isinstance(custom, dict) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in custom.items()):
        raise ValueError(f"custom_data must be a mapping of strings to strings, not a "
                         f"{type(custom).__name__}" + (" of other types" if isinstance(
                             custom, dict) else ""))
    hashes = {}
    for entry in info.get("topics_with_message_count") or []:
        meta = entry.get("topic_metadata") if isinstance(entry, dict) else None
        if not isinstance(meta, dict) or not isinstance(meta.get("name"), str):
            raise ValueError("a topics_with_message_count entry without topic_metadata.name")
        hashes[meta["name"]] = str(meta.get("type_description_hash") or "")
    return {**info, "custom_data": custom, "hashes": hashes}


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return " ".join(text.split())
