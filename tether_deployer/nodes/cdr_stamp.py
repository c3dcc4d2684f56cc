"""The stamp of a CDR message read from its bytes, without decoding it (the live view's log
time: nodes.live_view)."""

from __future__ import annotations

import struct

_STAMP = {True: struct.Struct("<iI"), False: struct.Struct(">iI")}  # sec, nanosec
_STAMPED_FIRST_FIELDS = ("std_msgs/Header", "builtin_interfaces/Time")


def starts_with_stamp(cls) -> bool:
    """Whether a message class's first field is a std_msgs/Header or a builtin_interfaces/Time
    (so stamp_ns reads its stamp)."""
    return next(iter(cls.get_fields_and_field_types().values()), "") in _STAMPED_FIRST_FIELDS


def stamp_ns(data: bytes) -> int | None:
    """The stamp (ns) of a CDR message whose first field is a std_msgs/Header or a
    builtin_interfaces/Time (both begin with int32 sec, uint32 nanosec right after the
    4-byte encapsulation header); None if the bytes are too short to hold one."""
    if len(data) < 12:
        return None
    sec, nanosec = _STAMP[bool(data[1] & 1)].unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec
