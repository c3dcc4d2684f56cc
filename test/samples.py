"""A TetherState sample for single-node tests (plain values, SI units)."""

import math

from tether_deployer_msgs.msg import TetherState

AMP_50 = math.radians(50.0)


def state_msg(step, alpha=0.1, alpha_rate=0.001, amplitude_rad=AMP_50,
              attached=True, stamp_s=None):
    m = TetherState()
    m.header.stamp.sec = step if stamp_s is None else stamp_s
    m.step = step
    m.alpha_rad, m.alpha_rate_rad_s = alpha, alpha_rate
    m.length_m = m.reel_length_m = 25000.0
    m.tension_n = 1.0
    m.true_anomaly_rad = 0.001 * step
    m.true_anomaly_rate_rad_s = 0.00117
    m.orbit_radius_m = 6645.0e3
    m.amplitude_estimate_rad = amplitude_rad
    m.capsule_attached = attached
    return m

