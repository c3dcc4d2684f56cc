"""Fault rows of the estimator in the loop (docs/reliability.md): bad sensor readings, bursts of
forged readings on every channel, and an angle sensor that jumps so far the filter diverges.

The mission is the campaign's short one (faultlab.campaign.SHORT) flown on config/sensors.yaml's
sensor suite through the estimator node (state_source estimate). A probe node publishes bad
readings onto the plant's sensor topics next to the real ones; the divergence row moves the
plant's own exit-angle sensor (its bias, in nodes.sensors' model) by 0.3 rad for good.

forged_reading and burst build the forged readings (here as messages, in test_estimation.py fed
to the filter directly): one pattern of attack, one place.
"""

from __future__ import annotations

import dataclasses
import math

from sensor_msgs.msg import JointState

from tether_deployer.core.sensors import Measurement
from tether_deployer.nodes.sensors import (
    EXIT_ANGLE_TOPIC,
)
from tether_deployer.reports.sensing import sensor_suite

BURST = 25  # issue 23's attack: 25 forged readings at one stamp
DRIFT = 60  # forged readings of a slow drift
BURST_KINDS = ("same_stamp", "alternating", "slow_drift")
BURST_CHANNELS = ("exit_angle", "gnss", "tension", "reel_length", "reel_rate")
# how far off a forged reading is: rad, rad (the GNSS fix turned), N (to 0: slack), m, m/s
FAR = {"exit_angle": 0.5, "gnss": 0.5, "tension": -1e9, "reel_length": 1000.0,
       "reel_rate": 5.0}


def forged_reading(m: Measurement, stamp_s: float, off: float) -> Measurement:
    """m moved by off (its channel's unit; the GNSS fix turned by off rad about the mother;
    the tension floored at 0), stamped stamp_s."""
    if m.channel == "gnss":
        x, y = m.value
        dist, angle = math.hypot(x, y), math.atan2(-y, -x) + off
        value = (-dist * math.cos(angle), -dist * math.sin(angle))
    elif m.channel == "tension":
        value = max(0.0, m.value + off)
    else:
        value = m.value + off
    return dataclasses.replace(m, stamp_s=stamp_s, arrival_s=max(stamp_s, m.arrival_s),
                               value=value)


def burst(kind: str, m: Measurement, now_s: float, period_s: float
          ) -> tuple[list[Measurement], list[Measurement]]:
    """(before, after): the forged readings of one burst, to deliver before and after the
    genuine reading m (its channel's readings period_s apart) at time now_s:
      same_stamp   BURST readings FAR off, all stamped now_s;
      alternating  m again and one FAR off at m's stamp, BURST times;
      slow_drift   DRIFT readings at fresh stamps between m and the reading before it,
                   drifting off by half a sigma a reading (the angle, the GNSS: inside the
                   gate at first) or to FAR off (the tension and the encoder), delivered
                   before m for the encoder (taken on arrival), after it for the rest."""
    far = FAR[m.channel]
    if kind == "same_stamp":
        return [], [forged_reading(m, now_s, far) for _ in range(BURST)]
    if kind == "alternating":
        return [], [r for _ in range(BURST) for r in (m, forged_reading(m, m.stamp_s, far))]
    sigma = m.sigma / math.hypot(*m.value) if m.channel == "gnss" else m.sigma
    step = 0.5 * sigma if m.channel in ("exit_angle", "gnss") else max(far, -10.0) / DRIFT
    forged = [forged_reading(m, m.stamp_s - period_s * (1.0 - (i + 1) / (DRIFT + 1)),
                             (i + 1) * step) for i in range(DRIFT)]
    return (forged, []) if m.channel in ("reel_length", "reel_rate") else ([], forged)


def _campaign():
    from . import campaign  # at call time: campaign lists these rows (SENSING) in its own

    return campaign

BAD_AT_STEP = 300
JUMP_AT_STEP = 500
JUMP_RAD = 0.3


def _estimated_config(**changes):
    cfg = _campaign().short_config()
    return cfg.replace(state_source="estimate", **{**sensor_suite(cfg), **changes})


def _angle_msg(stamp_s: float, value: float) -> JointState:
    msg = JointState()
    msg.header.frame_id = "orbital"
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_s * 1e9 + 0.5), 10**9)
    msg.name = ["tether_exit"]
    msg.position = [value]
    return msg


def _released_at_the_vertical(row, got: dict, cfg) -> None:
    sep, rel = got["separation"], got["release"]
    row.check("released once", got["status"] == "released"
              and got["messages_by_topic"]["separation"] == 1 and sep is not None)
    if sep is None:
        return
    row.check("alpha_rate > 0, |alpha| within one step of alpha_rate",
              sep["alpha_rate_rad_s"] > 0.0
              and abs(rel["alpha_rad"]) <= sep["alpha_rate_rad_s"] / cfg.control_rate_hz)


def bad_sensor_readings():
    kinds = {"not_finite": "NaN", "stale": "stamped 60 s ago", "out_of_order": "stamped 3 s ago "
             "(before the fused horizon)", "gate": "0.5 rad off the truth",
             "saturated": "at the sensor's +1.396 rad limit"}
    c = _campaign()
    row = c.Row("bad sensor readings (estimator in the loop)", "lockstep",
              "at step 300, one exit-angle reading each: " + ", ".join(kinds.values()),
              "each refused and counted by its kind, never fused; no divergence; released "
              "once at the vertical")
    cfg = _estimated_config()

    def setup(probe):
        probe.notes["pub"] = probe.node.create_publisher(JointState, EXIT_ANGLE_TOPIC, 10)

    def on_state(probe, m):
        if m.step != BAD_AT_STEP:
            return
        now = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
        pub = probe.notes["pub"]
        for stamp, value in ((now, math.nan), (now - 60.0, 0.0), (now - 3.0, m.alpha_rad),
                             (now, m.alpha_rad + 0.5), (now, 1.396)):
            pub.publish(_angle_msg(stamp, value))

    got, _probe = c._attacked_mission(row, cfg, on_state, setup)
    est = got.get("estimator") or {}
    rejected = est.get("rejected", {})
    for kind in kinds:
        row.check(f"refused as {kind}", rejected.get(kind, 0) >= 1)
    row.check("not diverged", est.get("diverged") is False)
    _released_at_the_vertical(row, got, cfg)
    sep = got["separation"]
    row.outcome = (f"estimator refused {', '.join(f'{k} {rejected.get(k, 0)}' for k in kinds)}"
                   f", slack {rejected.get('slack', 0)}; diverged {est.get('diverged')}; "
                   + (f"released once at t = {sep['stamp_s']:.0f} s, alpha "
                      f"{got['release']['alpha_rad']:.2e} rad, alpha_rate "
                      f"{sep['alpha_rate_rad_s']:.2e} rad/s" if sep else "no release"))
    return row


def estimator_divergence():
    c = _campaign()
    row = c.Row("angle sensor jumps: the estimator diverges", "lockstep",
              f"at step {JUMP_AT_STEP} the exit-angle sensor's bias jumps by {JUMP_RAD} rad "
              "and stays (relative GNSS off: nothing else sees the angle)",
              f"the gate refuses {20} readings in a row: the estimator says it diverged "
              "(/diagnostics ERROR, NaN estimates); the controller holds the reel; the release "
              "logic stays disarmed: no release")
    cfg = _estimated_config(sensor_gnss_dropout=1.0, time_limit_orbits=1.0)

    def on_state(probe, m):
        if m.step == JUMP_AT_STEP:
            probe.plant.sensors.suite.channels["exit_angle"].bias += JUMP_RAD
        if m.step == JUMP_AT_STEP + 100:
            probe.notes["armed_after"] = probe.release.trigger.armed
            probe.notes["reel_rate"] = m.reel_rate_mps

    got, probe = c._attacked_mission(row, cfg, on_state)
    est = got.get("estimator") or {}
    f = got["faults"]
    row.check("diverged", est.get("diverged") is True)
    row.check("no separation", got["messages_by_topic"]["separation"] == 0)
    row.check("release logic disarmed", probe.notes.get("armed_after") is False)
    row.check("controller held on the NaN estimates",
              f["controller_rejected"]["invalid"] >= 100 and abs(probe.notes.get(
                  "reel_rate", 1.0)) < 1e-9)
    row.outcome = (f"diverged {est.get('diverged')} (gate refusals "
                   f"{est.get('rejected', {}).get('gate', 0)}); controller refused invalid "
                   f"{f['controller_rejected']['invalid']}, safety holds "
                   f"{f['controller_safety_holds']}, reel rate "
                   f"{probe.notes.get('reel_rate', math.nan):.3f} m/s 100 steps after the jump; "
                   f"release armed then {probe.notes.get('armed_after')}; separations "
                   f"{got['messages_by_topic']['separation']}; status {got['status']}")
    return row


SENSING = (bad_sensor_readings, estimator_divergence)
