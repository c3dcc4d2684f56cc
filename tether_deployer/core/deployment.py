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
from typing import NamedTuple

from .control import SwingController, braking_rate_mps
from .models import radial_tidal_and_centripetal
from .reel import MODE_BRAKE, MODE_HOLD, MODE_RATE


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


class Command(NamedTuple):
    """One reel command: mode (core.reel MODE_RATE / MODE_HOLD / MODE_BRAKE), the rate [m/s]
    in MODE_RATE and the brake force [N] in MODE_BRAKE (a tuple: one per control step)."""

    mode: int
    reel_rate_mps: float = 0.0
    brake_force_n: float = 0.0

    @property
    def hold(self) -> bool:
        return self.mode == MODE_HOLD


PHASE_STATIC = "deploy_static"  # the static law (all of a static deployment, stage 1 of dynamic)
PHASE_BRAKE = "deploy_brake"  # dynamic stage 2: payout against the brake
PHASE_HANDOVER = "handover"  # blend from the deployment into the swing law
PHASE_SWING = "swing"  # the paper's law (and its hold latch)


class MissionSequencer:
    """The controller's phases on sampled states: deployment (cfg.deployment), hand-over, then
    the swing law with its hold latch (control.SwingController). What the controller node and
    core.plant.run_sampled_mission run; core.simulate applies the same laws in continuous time.

    command() takes one sample (SI: time [s], the TetherState quantities) and returns a Command.
    Phase changes happen on the first sample past their threshold: the brake stage when the reel
    length reaches deploy_stage1_length_m - handover_length_m, the hand-over at
    initial_length_m - handover_length_m.
    """

    def __init__(self, cfg, swing: SwingController | None = None):
        self.cfg = cfg
        self.omega = cfg.orbit.mean_motion_rad_s
        self.mu = cfg.orbit.mu_m3_s2
        self.swing = swing or SwingController(cfg.lambda_m, cfg.target_amplitude_rad,
                                              cfg.reel_rate_max_mps)
        self.phase = PHASE_SWING if cfg.deployment == "none" else PHASE_STATIC
        self.stage_start: tuple[float, float] | None = None  # brake stage: length, speed
        self.handover: tuple[float, float] | None = None  # time, reel rate at its start
        self.transitions: list[dict] = []  # each phase change: phase, time, reel length, rate

    def _enter(self, phase: str, time_s: float, reel_length_m: float,
               reel_rate_mps: float) -> None:
        self.phase = phase
        self.transitions.append({"phase": phase, "time_s": time_s,
                                 "reel_length_m": reel_length_m, "reel_rate_mps": reel_rate_mps})
        if phase == PHASE_BRAKE:
            self.stage_start = (reel_length_m, max(0.0, reel_rate_mps))
        elif phase == PHASE_HANDOVER:
            self.handover = (time_s, reel_rate_mps)

    def record(self, phase: str) -> dict | None:
        """The transition into phase (the first), or None."""
        return next((t for t in self.transitions if t["phase"] == phase), None)

    def _static_rate(self, reel_length_m: float) -> float:
        return static_law_rate_mps(self.cfg, self.omega, reel_length_m)

    def _deployment_rate(self, time_s: float, reel_length_m: float) -> float:
        """During the hand-over: what the deployment alone would command now."""
        if self.cfg.deployment == "static":
            return self._static_rate(reel_length_m)
        t0, rate0 = self.handover
        return braking_rate_mps(rate0, self.cfg.deploy_accel_mps2, time_s - t0)

    def command(self, time_s: float, reel_length_m: float, reel_rate_mps: float, alpha: float,
                alpha_rate: float, length_m: float, length_rate_mps: float,
                theta_dot: float, orbit_radius_m: float, amplitude_rad: float) -> Command:
        cfg = self.cfg
        if not self.swing.enabled:
            return Command(MODE_HOLD)  # disabled: hold the reel in every phase
        if self.phase == PHASE_STATIC:
            if reel_length_m < static_target_m(cfg) - cfg.handover_length_m:
                return Command(MODE_RATE, self._static_rate(reel_length_m))
            self._enter(PHASE_BRAKE if cfg.deployment == "dynamic" else PHASE_HANDOVER, time_s,
                        reel_length_m, reel_rate_mps)
        if self.phase == PHASE_BRAKE:
            if reel_length_m < cfg.initial_length_m - cfg.handover_length_m:
                force = brake_stage_force_n(cfg, self.stage_start, reel_length_m,
                                            self.mu / orbit_radius_m**3, theta_dot, alpha,
                                            alpha_rate, length_m, length_rate_mps)
                return Command(MODE_BRAKE, brake_force_n=force)
            self._enter(PHASE_HANDOVER, time_s, reel_length_m, reel_rate_mps)
        hold, law = self.swing.command(alpha_rate, amplitude_rad)
        if hold:
            return Command(MODE_HOLD)
        if self.phase == PHASE_HANDOVER:
            w = handover_weight(time_s - self.handover[0], cfg.handover_s)
            if w >= 1.0:
                self._enter(PHASE_SWING, time_s, reel_length_m, reel_rate_mps)
            else:
                law = (1.0 - w) * self._deployment_rate(time_s, reel_length_m) + w * law
        return Command(MODE_RATE, law)
