"""The hot subscriptions read TetherState and ReelCommand from their bytes (nodes.topics:
state_from_cdr, command_from_cdr): bound here to rclpy's own serialization of every field of
the message definitions, for any frame_id (its length moves every field after it)."""

import math
import random
import struct
from pathlib import Path

import pytest
from rclpy.serialization import serialize_message

from tether_deployer.nodes.topics import command_from_cdr, fields_of, state_from_cdr
from tether_deployer_msgs.msg import ReelCommand, TetherState

SPECIAL = (math.nan, math.inf, -math.inf, -0.0, 5e-324, 1.7976931348623157e308)


def _fill(msg, rng: random.Random, frame_id: str):
    msg.header.stamp.sec = rng.randint(-2**31, 2**31 - 1)
    msg.header.stamp.nanosec = rng.randint(0, 2**32 - 1)
    msg.header.frame_id = frame_id
    for name, kind in msg.get_fields_and_field_types().items():
        if kind == "double":
            setattr(msg, name, rng.choice(SPECIAL) if rng.random() < 0.3 else
                    rng.uniform(-1e7, 1e7))
        elif kind == "uint64":
            setattr(msg, name, rng.choice((0, 2**64 - 1, rng.randint(0, 2**64 - 1))))
        elif kind == "uint8":
            setattr(msg, name, rng.randint(0, 255))
        elif kind == "boolean":
            setattr(msg, name, rng.random() < 0.5)
    return msg


def _defined_fields(name: str) -> list[str]:
    """The field names of msg_defs/msg/<name>.msg in order, the Header and the constants
    (`uint8 MODE_RATE=0`) left out."""
    text = (Path(__file__).parents[1] / "msg_defs" / "msg" / f"{name}.msg").read_text()
    lines = (line.split("#")[0].split() for line in text.splitlines())
    return [words[1] for words in lines if len(words) >= 2 and words[1] != "header"
            and "=" not in words[1]]


def _same(a, b) -> bool:
    return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


@pytest.mark.parametrize("cls, read, fields", [
    (TetherState, state_from_cdr, fields_of("TetherState")),
    (ReelCommand, command_from_cdr, fields_of("ReelCommand"))])
def test_every_field_reads_back_as_rclpy_serialized_it(cls, read, fields):
    # every field of msg_defs/'s definition but the header is read, in its order
    assert list(fields) == _defined_fields(cls.__name__)
    rng = random.Random(25)
    for length in range(0, 19):  # every alignment of the fields after the frame_id
        for _ in range(20):
            msg = _fill(cls(), rng, "".join(rng.choice("abcdé_/") for _ in range(length)))
            view = read(serialize_message(msg))
            assert view.header.stamp.sec == msg.header.stamp.sec
            assert view.header.stamp.nanosec == msg.header.stamp.nanosec
            assert view.header.frame_id == msg.header.frame_id
            for name in fields:
                assert _same(getattr(view, name), getattr(msg, name)), (name, length)
                assert type(getattr(view, name)) is type(getattr(msg, name)), name


def test_bytes_in_another_encoding_are_read_by_rclpy():
    """Big-endian CDR (encapsulation 0x0000), written here field by field: not read by the
    little-endian layout, but by rclpy's deserialize_message, to the same values."""
    frame = b"orbital\x00"
    head = struct.pack(">iII", 7, 123, len(frame)) + frame
    pad = b"\x00" * (-len(head) % 8)
    kinds = list(TetherState.get_fields_and_field_types().values())[1:]
    assert kinds[0] == "uint64" and kinds[-1] == "boolean"
    doubles = len(kinds) - 2
    assert kinds[1:-1] == ["double"] * doubles
    body = struct.pack(f">Q{doubles}d?", 42, *[0.5 * k for k in range(doubles)], True)
    msg = state_from_cdr(b"\x00\x00\x00\x00" + head + pad + body)
    assert type(msg) is TetherState
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (
        7, 123, "orbital")
    assert msg.step == 42 and msg.tension_n == 3.0 and msg.capsule_attached is True
