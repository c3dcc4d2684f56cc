"""Deployment before the final phase (static or dynamic), and the hand-over to the swing law.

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

Dynamic deployment, YES2-like (two stages; YES2 held its first stage 3.4 km below Foton, then
deployed to 31.7 km and released during a swing through the vertical: Kruijff et al., "Summary
of data analysis of the YES2 tethered SpaceMail experiment", TU Delft repository): a first stage
by the static law to deploy_stage1_length_m, held near the vertical, then a fast second stage in
which the motor is idle and the tether slips off the spool against a friction brake
(Reel.MODE_BRAKE, FullDynamics.brake_payout_rate_mps). The length and speed profile comes from
the brake: its force tracks a speed reference with a feed-forward of the tension that would keep
the speed constant (the radial equation with l_ddot = 0),

    F_b = m l ((alpha_dot + theta_dot)^2 + n2 (3 cos^2 alpha - 1)) + m k (l_dot - v_ref(l0)),

clamped to [brake_force_min_n, brake_force_max_n], so that l_ddot ~ -k (l_dot - v_ref) while the
brake can deliver it. v_ref accelerates at deploy_accel_mps2 (in length: v dv/dl = a), cruises at
deploy_speed_max_mps and brakes at the same rate to stop at L (`reference_speed_mps`). The fast
radial motion swings the tether ahead of the vertical (Coriolis: alpha < 0), and the braking at
the end swings it back. The hand-over starts handover_length_m before L: the reel's motor takes
over in rate mode, with the command blended from the brake's stopping profile into the swing law.
"""

from __future__ import annotations

import math

from .models import radial_tidal_and_centripetal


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


def reference_speed_mps(reel_length_m: float, start_length_m: float, start_speed_mps: float,
                        final_length_m: float, speed_max_mps: float, accel_mps2: float) -> float:
    """Speed reference of the brake stage [m/s]: up from start_speed at accel (per metre:
    v dv/dl = accel), at most speed_max, and down to zero at final_length at the same rate."""
    up = math.sqrt(start_speed_mps**2 + 2.0 * accel_mps2 * max(0.0, reel_length_m
                                                                 - start_length_m))
    down = math.sqrt(2.0 * accel_mps2 * max(0.0, final_length_m - reel_length_m))
    return min(speed_max_mps, up, down)


def brake_force_n(capsule_mass_kg: float, n2: float, theta_dot: float, alpha: float,
                  alpha_rate: float, length_m: float, length_rate_mps: float,
                  reference_mps: float, gain_per_s: float, force_min_n: float,
                  force_max_n: float) -> float:
    """Brake force [N] of the brake stage: the tension that keeps l_dot constant, plus speed
    feedback m k (l_dot - v_ref), within the brake's range. Uses measured quantities only (the
    capsule's length and its rate), so it never depends on its own payout rate."""
    hold_speed = capsule_mass_kg * radial_tidal_and_centripetal(n2, theta_dot, alpha, alpha_rate,
                                                                length_m)
    force = hold_speed + capsule_mass_kg * gain_per_s * (length_rate_mps - reference_mps)
    return min(force_max_n, max(force_min_n, force))


def static_target_m(cfg) -> float:
    """Where a config's static law deploys to: stage 1 of a dynamic deployment, else L."""
    return cfg.deploy_stage1_length_m if cfg.deployment == "dynamic" else cfg.initial_length_m


def static_law_rate_mps(cfg, omega: float, reel_length_m: float) -> float:
    """static_deployment_rate_mps with a config's gains, target and rate limit."""
    return static_deployment_rate_mps(reel_length_m, static_target_m(cfg), omega,
                                      cfg.deploy_rate_gain, cfg.deploy_approach_gain,
                                      cfg.reel_rate_max_mps)


def brake_stage_force_n(cfg, stage_start: tuple[float, float], reel_length_m: float,
                        n2: float, theta_dot: float, alpha: float, alpha_rate: float,
                        length_m: float, length_rate_mps: float) -> float:
    """The brake law of a config's brake stage (stage_start: its start length and speed):
    reference_speed_mps into brake_force_n."""
    reference = reference_speed_mps(reel_length_m, *stage_start, cfg.initial_length_m,
                                    cfg.deploy_speed_max_mps, cfg.deploy_accel_mps2)
    return brake_force_n(cfg.capsule_mass_kg, n2, theta_dot, alpha, alpha_rate, length_m,
                         length_rate_mps, reference, cfg.deploy_brake_gain_per_s,
                         cfg.brake_force_min_n, cfg.brake_force_max_n)
