"""TetherState samples for single-node tests, as the default mission's plant would publish them.

Every node takes a state as evidence only if it is self-consistent and continues the previous
one as the dynamics allow (mission.evidence): so the samples here are stamped at step * dt, in
the orbital frame, with the orbit radius of the default (circular) orbit and the amplitude
estimate of their own alpha and alpha_rate, and by default alpha moves at its rate
(alpha_ddot = 0), so that consecutive default samples are a possible motion.
"""

from tether_deployer_msgs.msg import TetherState

DT_S = 0.1  # the default control period
ARMED_RATE = 0.00196  # rad/s at the vertical: an amplitude estimate of 76 deg (above 74.5)
UNARMED_RATE = 0.0018  # 63 deg
RATE = 0.001  # rad/s, the default samples' rate (38 deg at the vertical)


def state_msg(step, alpha=None, alpha_rate=RATE, attached=True):
    """State `step`; alpha defaults to 0.1 rad + RATE * t (a motion the dynamics allow)."""
    from tether_deployer.core.averaging import amplitude_estimate_rad
    from tether_deployer.nodes.topics import ORBITAL_FRAME

    m = TetherState()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(round(step * DT_S * 1e9), 10**9)
    m.header.frame_id = ORBITAL_FRAME
    m.step = step
    m.alpha_rad = 0.1 + RATE * step * DT_S if alpha is None else alpha
    m.alpha_rate_rad_s = alpha_rate
    m.length_m = m.reel_length_m = 25000.0
    m.tension_n = 1.0
    m.true_anomaly_rad = 0.00117 * step * DT_S
    m.true_anomaly_rate_rad_s = 0.00117
    m.orbit_radius_m = 6645.0e3
    m.amplitude_estimate_rad = amplitude_estimate_rad(m.alpha_rad, alpha_rate, m.orbit_radius_m)
    m.capsule_attached = attached
    return m


def swing(step0, n, alpha0, alpha_rate):
    """n consecutive states with alpha moving at a constant rate (a motion the dynamics allow)."""
    return [state_msg(k, alpha0 + alpha_rate * (k - step0) * DT_S, alpha_rate)
            for k in range(step0, step0 + n)]


def vertical_crossing(step0, alpha_rate=ARMED_RATE, n=6):
    """n states crossing the vertical (alpha_rate > 0) between the 4th and the 5th (index 3
    and 4). Fed after a jump in the stream, the first is refused, the second starts the stream
    again and the third arms the release (two states at the target)."""
    return swing(step0, n, -3.5 * alpha_rate * DT_S, alpha_rate)


# The deployment configs shortened for the tests that check the phases' records, not the
# deployment's own figures (those fly the configs as they are: test_nodes_deployment's
# `recorded`): 8 km instead of 25 km and a lower target. Static: 13,808 steps at 0.5 Hz instead
# of 62,023; dynamic (a 1.5 km first stage, 4 m/s): 4,455 instead of 29,670.
DEPLOYMENT_CONFIGS = {"static": "config/static_then_swing.yaml",
                      "dynamic": "config/dynamic_then_swing.yaml"}
SHORT_DEPLOYMENTS = {
    "static": {"initial_length_m": 8000.0, "target_amplitude_deg": 45.0, "lambda_m": 1500.0},
    "dynamic": {"initial_length_m": 8000.0, "target_amplitude_deg": 30.0, "lambda_m": 300.0,
                "deploy_stage1_length_m": 1500.0, "deploy_speed_max_mps": 4.0},
}


def short_deployment(kind: str, **overrides):
    """The deployment config `kind` ('static' or 'dynamic'), shortened (SHORT_DEPLOYMENTS)."""
    from pathlib import Path

    from tether_deployer.core.config import load

    root = Path(__file__).resolve().parents[1]
    return load(root / DEPLOYMENT_CONFIGS[kind]).replace(**SHORT_DEPLOYMENTS[kind], **overrides)
