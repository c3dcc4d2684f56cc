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



DT_S = 0.1  # the default control period
ARMED_RATE = 0.00196  # rad/s at the vertical: an amplitude estimate of 76 deg (above 74.5)
UNARMED_RATE = 0.0018  # 63 deg


def plant_state(step, alpha, alpha_rate, attached=True):
    """A TetherState as the default mission's plant would publish it: stamped at step * dt,
    in the orbital frame, its orbit radius and amplitude estimate computed from the rest."""
    from tether_deployer.core.averaging import amplitude_estimate_rad
    from tether_deployer.nodes.topics import ORBITAL_FRAME

    m = state_msg(step, alpha, alpha_rate, attached=attached)
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(round(step * DT_S * 1e9), 10**9)
    m.header.frame_id = ORBITAL_FRAME
    m.true_anomaly_rad = 0.00117 * step * DT_S
    m.amplitude_estimate_rad = amplitude_estimate_rad(alpha, alpha_rate, m.orbit_radius_m)
    return m


def swing(step0, n, alpha0, alpha_rate):
    """n consecutive states with alpha moving at a constant rate (a motion the dynamics allow)."""
    return [plant_state(k, alpha0 + alpha_rate * (k - step0) * DT_S, alpha_rate)
            for k in range(step0, step0 + n)]


def vertical_crossing(step0, alpha_rate=ARMED_RATE, n=6):
    """n states crossing the vertical (alpha_rate > 0) between the 4th and the 5th (index 3
    and 4). Fed after a jump in the stream, the first is refused, the second starts the stream
    again and the third arms the release (two states at the target)."""
    return swing(step0, n, -3.5 * alpha_rate * DT_S, alpha_rate)
