"""tether_deployer_msgs: field names and types as specified, and CDR round trips with real rclpy."""

import math

import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Vector3
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Header

from tether_deployer_msgs.msg import ReelCommand, Separation, TetherState

EXPECTED_FIELDS = {
    TetherState: {
        "header": "std_msgs/Header",
        "step": "uint64",
        "alpha_rad": "double",
        "alpha_rate_rad_s": "double",
        "length_m": "double",
        "length_rate_mps": "double",
        "reel_length_m": "double",
        "reel_rate_mps": "double",
        "tension_n": "double",
        "true_anomaly_rad": "double",
        "true_anomaly_rate_rad_s": "double",
        "orbit_radius_m": "double",
        "amplitude_estimate_rad": "double",
        "out_of_plane_rad": "double",
        "out_of_plane_rate_rad_s": "double",
        "capsule_attached": "boolean",
    },
    ReelCommand: {
        "header": "std_msgs/Header",
        "mode": "uint8",
        "reel_rate_mps": "double",
        "brake_force_n": "double",
        "sequence": "uint64",
        "state_step": "uint64",
    },
    Separation: {
        "header": "std_msgs/Header",
        "true_anomaly_rad": "double",
        "alpha_rad": "double",
        "alpha_rate_rad_s": "double",
        "length_m": "double",
        "amplitude_rad": "double",
        "delta_h_m": "double",
        "perigee_radius_m": "double",
        "perigee_altitude_m": "double",
        "capsule_position_m": "geometry_msgs/Point",
        "capsule_velocity_mps": "geometry_msgs/Vector3",
    },
}


def header(sec: int, nanosec: int, frame_id: str) -> Header:
    return Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame_id)


def tether_state() -> TetherState:
    return TetherState(
        header=header(1_234_567, 890_123_456, "orbital"),
        step=2**63 + 12_345,  # above the int64 range: checks the field is really unsigned
        alpha_rad=-0.7853981633974483,
        alpha_rate_rad_s=1.25e-3,
        length_m=30_012.5,
        length_rate_mps=-2.75,
        reel_length_m=29_987.25,
        reel_rate_mps=7.125,
        tension_n=18.0625,
        true_anomaly_rad=math.pi / 3,
        true_anomaly_rate_rad_s=1.1e-3,
        orbit_radius_m=6_378_137.0 + 250_000.5,
        amplitude_estimate_rad=0.4375,
        capsule_attached=True,
        out_of_plane_rad=-0.0625,
        out_of_plane_rate_rad_s=2.5e-4,
    )


def reel_command() -> ReelCommand:
    return ReelCommand(
        header=header(42, 7, "reel"),
        mode=ReelCommand.MODE_HOLD,
        reel_rate_mps=-3.5,
        brake_force_n=0.25,
        sequence=2**64 - 2,
        state_step=987_654_321,
    )


def separation() -> Separation:
    return Separation(
        header=header(86_400, 500_000_000, "orbital"),
        true_anomaly_rad=2.5,
        alpha_rad=0.61,
        alpha_rate_rad_s=-4.5e-4,
        length_m=31_700.75,
        amplitude_rad=0.6625,
        delta_h_m=-152_000.125,
        perigee_radius_m=6_378_137.0 + 60_000.25,
        perigee_altitude_m=60_000.25,
        capsule_position_m=Point(x=6_650_000.5, y=-12_000.25, z=3.75),
        capsule_velocity_mps=Vector3(x=-15.5, y=7_600.125, z=-0.0625),
    )


SAMPLES = [tether_state, reel_command, separation]


def flatten(msg, prefix=""):
    """Every leaf field of a message as {dotted name: value}."""
    out = {}
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(value, "get_fields_and_field_types"):
            out.update(flatten(value, prefix + name + "."))
        else:
            out[prefix + name] = value
    return out


@pytest.mark.parametrize("msg_type", list(EXPECTED_FIELDS), ids=lambda t: t.__name__)
def test_fields_and_types(msg_type):
    assert msg_type.get_fields_and_field_types() == EXPECTED_FIELDS[msg_type]
    # Same order as specified, too.
    assert list(msg_type.get_fields_and_field_types()) == list(EXPECTED_FIELDS[msg_type])


def test_reel_command_constants():
    assert ReelCommand.MODE_RATE == 0
    assert ReelCommand.MODE_HOLD == 1
    assert ReelCommand.MODE_BRAKE == 2
    assert ReelCommand().mode == ReelCommand.MODE_RATE
    # the core's reel modes are the message's
    from tether_deployer.core import reel

    assert (reel.MODE_RATE, reel.MODE_HOLD, reel.MODE_BRAKE) == (
        ReelCommand.MODE_RATE, ReelCommand.MODE_HOLD, ReelCommand.MODE_BRAKE)


@pytest.mark.parametrize("make", SAMPLES, ids=lambda f: f.__name__)
def test_round_trip(make):
    original = make()
    data = serialize_message(original)
    assert isinstance(data, bytes) and len(data) > 0
    copy = deserialize_message(data, type(original))
    assert copy is not original
    fields = flatten(original)
    assert flatten(copy) == fields
    # The sample must exercise every field with a non-default value.
    defaults = flatten(type(original)())
    unchanged = sorted(k for k in fields if fields[k] == defaults[k])
    assert unchanged == [], f"fields left at their defaults: {unchanged}"
    assert copy == original


def test_round_trip_reel_command_rate_mode():
    cmd = ReelCommand(mode=ReelCommand.MODE_RATE, reel_rate_mps=0.5, sequence=1, state_step=0)
    copy = deserialize_message(serialize_message(cmd), ReelCommand)
    assert copy.mode == ReelCommand.MODE_RATE
    assert copy.reel_rate_mps == 0.5


def test_separation_frame_is_orbital():
    assert separation().header.frame_id == "orbital"
    assert tether_state().header.frame_id == "orbital"
