"""Message definitions and RIHS01 type hashes for the bag, without ROS.

rosbags' typestore for ROS 2 Jazzy knows the standard interfaces (std_msgs, geometry_msgs,
rosgraph_msgs, diagnostic_msgs, ...); tether_deployer_msgs is registered from its .msg files (the
installed share folder, found through AMENT_PREFIX_PATH / ament_index, else msg_defs/ in this
repository). rosbags' RIHS01 hashes of these equal the ones rosidl generates (the
type_hashes in share/<pkg>/msg/<Type>.json; test/test_bag.py checks it).
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

MSGS_PACKAGE = "tether_deployer_msgs"
_REPO_MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"


def _msg_dirs() -> list[Path]:
    dirs = []
    try:
        from ament_index_python.packages import get_package_share_directory

        dirs.append(Path(get_package_share_directory(MSGS_PACKAGE)) / "msg")
    except Exception:  # noqa: BLE001 - no ament index (ROS-free use): try the prefixes
        for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
            if prefix:
                dirs.append(Path(prefix) / "share" / MSGS_PACKAGE / "msg")
    dirs.append(_REPO_MSG_DIR)
    return [d for d in dirs if d.is_dir()]


@functools.cache
def typestore():
    """A rosbags Typestore (ROS 2 Jazzy) with tether_deployer_msgs registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    dirs = _msg_dirs()
    if not dirs:
        raise ValueError(f"cannot find the .msg files of {MSGS_PACKAGE}")
    types = {}
    for path in sorted(dirs[0].glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"{MSGS_PACKAGE}/msg/{path.stem}"))
    store.register(types)
    return store


def definition(msgtype: str) -> tuple[str, str]:
    """(definition as rosbag2 embeds it, 'RIHS01_...' hash) of e.g. 'std_msgs/msg/String'."""
    store = typestore()
    msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
    return msgdef, store.hash_rihs01(msgtype)


def deserialize(data: bytes, msgtype: str):
    """A rosbags message object (plain Python dataclass) from CDR bytes."""
    return typestore().deserialize_cdr(data, msgtype)
