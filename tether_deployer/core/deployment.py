"""Static deployment before the final phase, and the hand-over to the swing law.

Static deployment (Beletsky and Levin, *Dynamics of Space Tether Systems*, 1993, the paper's
ref. 1; see also the review of Yu, Wen and Jin, Acta Mechanica Sinica 34(4), 2018): the tether
is paid out slowly enough to stay near the local vertical. With a reel-rate law in two parts,

    dl0/dt = omega * min(c * l0, k * (L - l0))          (0 <= dl0/dt <= the reel's limit)

the first part is the exponential deployment l0 ~ exp(c omega t): from the angular equation with
alpha_ddot = alpha_dot = 0 and l_dot / l = c omega, the tether then rests at the constant angle

    sin(2 alpha_e) = -(4/3) c          (alpha_e < 0: the Coriolis force carries it forward)

and the second part brings the length to L exponentially, so the tether returns towards the
vertical as the rate dies away. Near L the command is blended into the swing law over a window
(`handover_weight`), so that the commanded rate has no jump.
"""

from __future__ import annotations

import math


def equilibrium_angle_rad(rate_gain: float) -> float:
    """alpha_e of an exponential deployment at dl0/dt = rate_gain * omega * l0 (circular)."""
    if not 0.0 <= rate_gain <= 0.75:
        raise ValueError(f"deploy_rate_gain: must be in [0, 0.75], got {rate_gain}")
    return -0.5 * math.asin(4.0 * rate_gain / 3.0)


def static_deployment_rate_mps(reel_length_m: float, final_length_m: float, omega: float,
                               rate_gain: float, approach_gain: float,
                               rate_limit_mps: float) -> float:
    """Reel rate [m/s] of the static deployment law, paying out, within the reel's limit."""
    rate = omega * min(rate_gain * reel_length_m, approach_gain * (final_length_m - reel_length_m))
    return min(rate_limit_mps, max(0.0, rate))


def handover_weight(elapsed_s: float, window_s: float) -> float:
    """0 -> 1 over the window with zero slope at both ends (smoothstep): the weight of the
    swing law against the deployment law."""
    if window_s <= 0.0:
        return 1.0
    s = min(1.0, max(0.0, elapsed_s / window_s))
    return s * s * (3.0 - 2.0 * s)
