"""Forged sensor readings (issue 23's bursts), as plain data: no ROS here, so the estimator's
pure tests (test_estimation.py) use them without importing a message package. faultlab.sensing
delivers them on the sensor topics."""

from __future__ import annotations

import dataclasses
import math

from tether_deployer.core.sensors import Measurement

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
