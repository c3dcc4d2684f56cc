"""A CrashSafeWriter in a child process: the recording process only queues the bytes.

Writing a message with rosbags costs about 10 us of Python; a lockstep mission publishes some
40,000 messages per second, so writing in the mission's own thread would slow it by a third.
WriterProcess runs `python -m tether_deployer.bag.sink` (no rclpy in it) and sends it batches
of (connection index, timestamp, bytes) through a pipe, one pickle per batch, from send() (the
recorder calls it every flush interval); the child writes and flushes each batch with
CrashSafeWriter, so the bag is durable at most about one flush interval after the messages
arrived. When the recording process dies, the child reads end-of-file and closes the bag: it
is complete with everything sent. close() ends the stream and waits for the child.

When the child cannot write (a full disk), it prints BagWriteError's one line on stderr and exits
with EXIT_WRITE_FAILED, leaving the bag for `bag recover`; the next send() or close() raises
BagWriteError with that line, once (the writer is then `failed` and does nothing more).
"""

from __future__ import annotations

import json
import os
import pickle
import struct
import subprocess
import sys

_LEN = struct.Struct("<Q")
EXIT_WRITE_FAILED = 3


class WriterProcess:
    """Same interface as CrashSafeWriter (add_topic, write, flush, close, counts, path)."""

    def __init__(self, path, storage: str = "mcap", *, flush_interval_s: float = 0.5,
                 custom_data: dict | None = None, topics: list[tuple[str, str, dict]] = (),
                 mcap_metadata: dict | None = None):
        from pathlib import Path

        from .writer import STORAGES

        if storage not in STORAGES:
            raise ValueError(f"storage must be one of {', '.join(STORAGES)}, got {storage!r}")
        self.path = Path(path)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise ValueError(f"bag {self.path}: exists already (not overwriting)")
        self.storage = storage
        self.flush_interval_s = flush_interval_s
        self.counts: dict[str, int] = {}
        self._names: list[str] = []
        self.batch: list = []  # (connection, timestamp, bytes) not sent yet
        self.failed: str | None = None
        self._closed = False
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "tether_deployer.bag.sink"], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self._send({"path": str(self.path), "storage": storage,
                    "flush_interval_s": flush_interval_s, "custom_data": custom_data or {},
                    "mcap_metadata": mcap_metadata or {},
                    "topics": [list(t) for t in topics]})
        for name, _type, _qos in topics:
            self.counts[name] = 0
            self._names.append(name)

    def connection(self, topic: str) -> int:
        return self._names.index(topic)

    def write(self, conn: int, timestamp_ns: int, data: bytes) -> None:
        self.batch.append((conn, timestamp_ns, data))

    def write_many(self, items) -> None:
        """Queue (connection, timestamp_ns, bytes) items, in timestamp order."""
        self.batch.extend(items)

    def flush(self) -> None:
        """Send the queued messages to the writer process (which writes and flushes them)."""
        if self.batch and not self._closed and not self.failed:
            batch = self.batch[:]
            self.batch.clear()  # the same list: a recorder may hold its append
            for conn, _t, _d in batch:
                self.counts[self._names[conn]] += 1
            self._send(batch)

    def _send(self, obj) -> None:
        data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
        try:
            self._proc.stdin.write(_LEN.pack(len(data)) + data)
            self._proc.stdin.flush()
        except (BrokenPipeError, OSError):
            self._closed = True
            try:
                _out, err = self._proc.communicate(timeout=10.0)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                err = b""
            self._raise_failure(err)

    def _raise_failure(self, err: bytes):
        from .writer import BagWriteError

        lines = err.decode(errors="replace").strip().splitlines()
        if self._proc.returncode == EXIT_WRITE_FAILED and lines:
            self.failed = lines[-1]
            raise BagWriteError(self.failed)
        self.failed = (f"bag {self.path}: the writer process failed (exit status "
                       f"{self._proc.returncode}): {lines[-1] if lines else 'no message'}")
        raise ValueError(self.failed)

    def close(self, timeout_s: float = 60.0) -> None:
        """End the stream and wait for the child; raises (once) if it failed."""
        if self._closed:
            return
        self.flush()
        self._closed = True
        try:  # communicate() closes stdin: the end of the stream
            out, err = self._proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            raise ValueError(f"bag {self.path}: the writer process did not finish") from None
        if self._proc.returncode != 0:
            self._raise_failure(err)
        written = json.loads(out.decode() or "{}")
        if written != self.counts:
            raise ValueError(f"bag {self.path}: wrote {written}, sent {self.counts}")


def _read(stream):
    head = stream.read(_LEN.size)
    if len(head) < _LEN.size:
        return None
    (n,) = _LEN.unpack(head)
    data = stream.read(n)
    if len(data) < n:
        return None  # the sender died mid-batch: that batch is lost
    return pickle.loads(data)


def main() -> int:
    import signal

    from .writer import BagWriteError, CrashSafeWriter, qos_profile

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C goes to the recorder, which closes us

    stream = sys.stdin.buffer
    setup = _read(stream)
    if setup is None:
        return 1
    try:
        writer = CrashSafeWriter(setup["path"], setup["storage"],
                                 custom_data=setup["custom_data"], flush_interval_s=1e9,
                                 mcap_metadata=setup.get("mcap_metadata"))
        conns = [writer.add_topic(name, msgtype, qos_profile(**qos) if qos is not None else None)
                 for name, msgtype, qos in setup["topics"]]
        writer.flush()
        try:
            while (batch := _read(stream)) is not None:
                writer.write_many([(conns[conn], t, data) for conn, t, data in batch])
                writer.flush()
        finally:
            writer.close()
    except BagWriteError as exc:  # one line; the bag stays as flushed, for `bag recover`
        print(exc, file=sys.stderr)
        return EXIT_WRITE_FAILED
    os.write(1, json.dumps(writer.counts).encode())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
