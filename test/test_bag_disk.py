"""A full disk while recording: one line naming the disk and the bag, the recording stops cleanly
(standalone recorder: exit status 1; `mission --bag`: the mission goes on, then exit status 2),
and what was flushed stays recoverable.

The disk is a real 1 MiB tmpfs where it can be mounted (root), else those tests are skipped; the
writer's own test fills a disk through its open_file seam (an ENOSPC from write()), everywhere.
"""

import errno
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.context import Context
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from tether_deployer.bag import RECORDING_FILE, Bag, recover
from tether_deployer.bag.writer import BagWriteError, CrashSafeWriter, DurableFile
from tether_deployer.nodes.runner import free_domain
from tether_deployer.nodes.topics import DIAGNOSTICS_QOS, STATE_QOS
from tether_deployer_msgs.msg import TetherState

ROOT = Path(__file__).resolve().parents[1]
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"


class FullDisk(DurableFile):
    """A file on a disk with `room` bytes free: the write that does not fit writes what fits
    and fails with ENOSPC, as the kernel does."""

    room = 200_000

    def write(self, data):
        left = self.room - self.tell()
        if len(data) > left:
            if left > 0:
                super().write(memoryview(data)[:left])
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return super().write(data)


def _clocks(n, t0=1_800_000_000_000_000_000):
    msg = Clock()
    for i in range(n):
        msg.clock.sec = i
        yield t0 + i * 1000, serialize_message(msg)


def test_writer_on_a_full_disk(tmp_path):
    path = tmp_path / "full"
    writer = CrashSafeWriter(path, open_file=FullDisk, flush_interval_s=1e9)
    conn = writer.add_topic("/clock", CLOCK_TYPE)
    flushed = 0
    written = 0
    with pytest.raises(BagWriteError) as err:
        for t, data in _clocks(100_000):
            writer.write(conn, t, data)
            written += 1
            if written % 500 == 0:
                writer.flush()
                flushed = written
    line = str(err.value)
    assert "\n" not in line and str(path) in line and "no space left" in line
    assert f"filesystem {writer.failure_reason.split('filesystem ')[1]}" in line
    assert "bag recover" in line
    with pytest.raises(BagWriteError):  # failed: it stays failed
        writer.write(conn, 0, b"")
    writer.close()  # does nothing: the bag is left for recover
    assert (path / RECORDING_FILE).exists() and not (path / "metadata.yaml").exists()
    lines = []
    result = recover(path, warn=lines.append)
    assert result["messages"] >= flushed >= 3000
    assert not lines and result["kept"] is None  # the chunk cut short is no damage
    assert result["lost"]["truncated_tail_bytes"] > 0
    with Bag(path) as bag:
        secs = [m.clock.sec for _t, _t2, m in bag.messages()]
    assert secs == list(range(len(secs)))


@pytest.fixture
def small_disk(tmp_path):
    """A 1 MiB tmpfs (skipped where it cannot be mounted)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if os.geteuid() != 0 or subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(disk)],
            capture_output=True).returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)


def test_sqlite3_on_a_full_disk(small_disk):
    path = small_disk / "s"
    writer = CrashSafeWriter(path, "sqlite3", flush_interval_s=1e9)
    conn = writer.add_topic("/clock", CLOCK_TYPE)
    with pytest.raises(BagWriteError) as err:
        for i, (t, data) in enumerate(_clocks(10**6)):
            writer.write(conn, t, data + bytes(200))
            if i % 500 == 499:
                writer.flush()
    assert "\n" not in str(err.value) and str(small_disk) in str(err.value)
    assert str(path) in str(err.value) and "no space left" in str(err.value)
    copy = small_disk.parent / "s_copy"
    shutil.copytree(path, copy)
    assert recover(copy)["messages"] >= 500


def _recover_copy(bag: Path, to: Path) -> list[int]:
    shutil.copytree(bag, to)  # the full disk has no room for the recovered copy
    proc = subprocess.run([sys.executable, "-m", "tether_deployer", "bag", "recover", str(bag)],
                          capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "no space left" in proc.stderr and "nothing changed" in proc.stderr
    assert recover(to)["status"] == "recovered"
    with Bag(to) as b:
        return [m.step for _topic, _t, m in b.messages(["/tether/state"])]


def test_standalone_recorder_on_a_full_disk(small_disk, tmp_path):
    domain = free_domain()
    bag = small_disk / "rec"
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    recorder = subprocess.Popen(
        [sys.executable, "-m", "tether_deployer.nodes.recorder", "--ros-args",
         "-p", f"bag:={bag}", "-p", "flush_interval_s:=0.2"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    node = Node("filler", context=context)
    try:
        states = node.create_publisher(TetherState, "tether/state", STATE_QOS["lockstep"])
        diagnostics = node.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        deadline = time.monotonic() + 20.0
        while states.get_subscription_count() < 1 or diagnostics.get_subscription_count() < 1:
            assert time.monotonic() < deadline and recorder.poll() is None, "no recorder"
            time.sleep(0.05)
        time.sleep(0.3)
        big = DiagnosticArray(status=[DiagnosticStatus(
            name="filler", values=[KeyValue(key="pad", value="x" * 8000)])])
        msg = TetherState()
        step = 0
        deadline = time.monotonic() + 30.0
        while recorder.poll() is None:
            assert time.monotonic() < deadline, "the recorder did not stop on a full disk"
            msg.step = step
            states.publish(msg)
            if step % 4 == 0:
                diagnostics.publish(big)
            step += 1
            time.sleep(0.002)
        err = recorder.stderr.read()
    finally:
        if recorder.poll() is None:
            recorder.kill()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert recorder.returncode == 1, err
    assert "Traceback" not in err
    full = [line for line in err.splitlines() if "no space left" in line]
    assert len(full) == 1 and str(bag) in full[0] and str(small_disk) in full[0], err
    steps = _recover_copy(bag, tmp_path / "rec_copy")
    assert len(steps) > 200 and steps == list(range(steps[0], steps[0] + len(steps)))


def test_mission_bag_on_a_full_disk(small_disk, tmp_path):
    """The mission goes on (a recorder failing does not stop the nodes it watches), then
    `mission --bag` exits with status 2 and one line; the bag holds the mission up to the
    last flush before the disk filled, every state in order."""
    bag = small_disk / "m"
    proc = subprocess.run([sys.executable, "-m", "tether_deployer", "mission", "--set",
                           "control_rate_hz=0.5", "--bag", str(bag)], capture_output=True,
                          text=True, cwd=ROOT, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    full = [line for line in proc.stderr.splitlines() if "no space left" in line]
    assert len(full) == 1 and proc.stderr.splitlines()[-1] == full[0]
    assert str(bag) in full[0] and str(small_disk) in full[0] and "bag recover" in full[0]
    steps = _recover_copy(bag, tmp_path / "m_copy")
    # every step from the first, in order (a lockstep resend records a state twice)
    assert steps[0] == 0 and len(steps) > 1000 and steps == sorted(steps)
    assert sorted(set(steps)) == list(range(steps[-1] + 1))
