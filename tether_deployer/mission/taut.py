"""The taut-tether law (control_law: taut_swing): the swing law that keeps the tether taut.

The paper's swing law (mission.swing) with four additions, each a kernel below and derived in
docs/derivation.md ("The taut-tether law"):

1. Tension guard. The tension the next command would give is predicted from the dynamics: the
   reduced model's radial equation (core.models.radial_tidal_and_centripetal, F = l ((alpha_dot
   + theta_dot)^2 + n2 (3 cos^2 alpha - 1))) for a rigid tether of line density rho carrying the
   capsule m_c, with the commanded reel acceleration a:

       T(s) = m_c (F - a) + rho integral_s^l (F s' / l - a) ds'     (s from the reel)

   the least of it over the tether (predicted_tension_min_n). The reel acceleration is capped so
   that this prediction, and the measured tension corrected by the same change of acceleration
   (T_meas - (m_c + rho l) (a - a_now)), stay at tension_min_n + taut_tension_margin_n: the reel
   stops paying out, or reels in, as the tension nears the floor.
2. Out-of-plane damping (out_of_plane_rate_mps). The out-of-plane libration beta obeys
   d/dt(l^2 beta_dot) = -l^2 W^2 beta, W^2 = (alpha_dot + theta_dot)^2 + 3 n2 cos^2 alpha, so
   its amplitude A (A^2 = beta^2 + beta_dot^2 / W^2) changes as d(A^2)/dt = -4 (l_dot / l)
   beta_dot^2 / W^2: paying out while the out-of-plane rate is large and reeling in near its
   turning points damps it. The law adds  u = k (beta_dot^2 - W^2 beta^2) / (beta_dot^2 + W^2
   beta^2), zero on average over a cycle, so d(ln A)/dt = -k / (2 l).
3. Payout toward the length cap: a constant taut_payout_bias_mps on top of the swing law, so
   that the tether grows toward reel_length_max_m while it pumps (the optimal profile pays out
   to the cap; the release's perigee drop grows with the length).
4. The final swing. After the hold latch (the target amplitude) the reel holds while the swing
   goes away from the vertical and reels in at taut_final_reel_in_mps on the swing toward it,
   up to the release at the crossing: what the optimal reel profile does (issue 26: the bound
   reels in at the rate limit over the last half-swing), since reeling in spins the libration up
   (l^2 (alpha_dot + theta_dot) is conserved) and its inward acceleration adds tension where the
   Coriolis term cuts it.
5. The reel's length limits: payout is capped at sqrt(a_max d) and d / CAP_APPROACH_S, d the
   distance left to reel_length_max_m less LENGTH_MARGIN_M, so that the reel never reaches its
   end stop (which ends a mission) and its deceleration fades out.
6. A jerk limit (JERK_TIME_S): the reel's acceleration changes gradually, since a step of it
   rings the tether's longitudinal mode with a tension swing of (m_c + rho l) times the step.

The law is registered in mission.rules' registry as "taut_swing" (TautSwingLaw: a sampled law,
its controller TautSwingController), so that a config's control_law: taut_swing chooses it
wherever mission.swing.controller_for makes the controller. Inputs are what the sensors give
(mission.rules.SampledInputs): alpha and its rate (the exit angle, through the
estimator with state_source: estimate), the reel's length and rate (encoder), the measured
tension (load cell), the orbit's rate and radius, the out-of-plane angle and rate
(TetherState.out_of_plane_rad, out_of_plane_rate_rad_s: the exit-angle sensor's second axis,
passed on without a noise model; docs/derivation.md). No rclpy, no integrator: the controller
node (onboard.controller) and flight.plant call it through mission.phases.MissionSequencer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..core.models import radial_tidal_and_centripetal
from . import rules as _rules
from .swing import hold_reached, machine_required, swing_law_rate_mps

#: the MissionConfig keys the law reads beyond the swing law's (a controller declares them)
TAUT_KEYS = ("control_law", "tension_min_n", "taut_tension_margin_n", "taut_out_of_plane_gain_mps",
             "taut_final_reel_in_mps", "taut_payout_bias_mps", "reel_accel_max_mps2",
             "reel_length_min_m", "reel_length_max_m", "tether_linear_density_kg_m")
LENGTH_MARGIN_M = 100.0  # payout stops this short of reel_length_max_m
#: the reel's acceleration changes by at most accel_max over this time (a jerk limit): a step
#: of the reel's acceleration rings the tether's longitudinal mode (about 17 s at 25 km) with a
#: tension swing of about (m_c + rho l) x the step, 0.5 N at the limit, more than the taut
#: mission's whole tension
JERK_TIME_S = 60.0
#: the reel approaches the law's rate as exp(-t / TRACKING_S): its acceleration fades out as it
#: arrives (at the jerk limit alone it would overshoot and stop on the rate limit at once)
TRACKING_S = 20.0
#: the law's rates stay within this share of reel_rate_max_mps (room for the approach)
RATE_SHARE = 0.95
#: the length cap's approach: at most sqrt(2 (a_max / 2) d), and d / CAP_APPROACH_S near the
#: cap, so that the reel's deceleration fades out instead of ending in a step
CAP_APPROACH_S = 300.0
#: below this out-of-plane amplitude the damping fades out (A^2 / (A^2 + A0^2)): its phase is
#: undefined at zero
OUT_OF_PLANE_FADE_RAD = math.radians(0.05)


TautInputs = _rules.SampledInputs  # one sample of what the law reads


def predicted_tension_min_n(capsule_mass_kg: float, density_kg_m: float, n2: float,
                            theta_dot: float, alpha: float, alpha_rate: float, length_m: float,
                            reel_accel_mps2: float) -> float:
    """The least tension along a rigid tether [N] (module docstring, 1.) at reel acceleration
    reel_accel_mps2 (positive: paying out faster). The tension at distance s from the reel is
    T(s) = m_c (F - a) + rho ((l^2 - s^2) F / (2 l) - (l - s) a), smallest at s = 0, s = l or
    where F s / l = a. With density 0 it is core.models.reduced_tension_n."""
    f = radial_tidal_and_centripetal(n2, theta_dot, alpha, alpha_rate, length_m)
    a, m, rho, ln = reel_accel_mps2, capsule_mass_kg, density_kg_m, length_m

    def t(s):
        return m * (f - a) + rho * ((ln * ln - s * s) * f / (2.0 * ln) - (ln - s) * a)
    best = min(t(0.0), t(ln))
    if f != 0.0 and 0.0 < a * ln / f < ln:
        best = min(best, t(a * ln / f))
    return best


def guard_accel_mps2(capsule_mass_kg: float, density_kg_m: float, n2: float, theta_dot: float,
                     alpha: float, alpha_rate: float, length_m: float, floor_n: float,
                     accel_max_mps2: float) -> float:
    """The largest reel acceleration in [-accel_max, accel_max] whose predicted least tension
    (predicted_tension_min_n) is at least floor_n; -accel_max if none is (bisection: the
    prediction falls as the acceleration rises)."""
    def ok(a):
        return predicted_tension_min_n(capsule_mass_kg, density_kg_m, n2, theta_dot, alpha,
                                       alpha_rate, length_m, a) >= floor_n
    lo, hi = -accel_max_mps2, accel_max_mps2
    if ok(hi):
        return hi
    if not ok(lo):
        return lo
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def out_of_plane_frequency_sq(n2, theta_dot, alpha, alpha_rate):
    """W^2 [1/s^2] of the out-of-plane libration: (alpha_dot + theta_dot)^2 + 3 n2 cos^2 alpha
    (4 n2 on the vertical at rest). Floats or numpy arrays."""
    return (alpha_rate + theta_dot) ** 2 + 3.0 * n2 * np.cos(alpha) ** 2


def out_of_plane_amplitude_rad(beta, beta_rate, frequency_sq):
    """A = sqrt(beta^2 + beta_dot^2 / W^2) [rad]: the out-of-plane amplitude of the frozen
    oscillator. Floats or numpy arrays."""
    return np.sqrt(beta * beta + beta_rate * beta_rate / frequency_sq)


def out_of_plane_rate_mps(beta, beta_rate, frequency_sq, gain_mps):
    """The reel rate [m/s] that damps the out-of-plane libration (module docstring, 2.):
    gain (beta_dot^2 - W^2 beta^2) / (beta_dot^2 + W^2 beta^2), faded out below
    OUT_OF_PLANE_FADE_RAD. Floats or numpy arrays."""
    kinetic = beta_rate * beta_rate / frequency_sq
    potential = beta * beta
    total = kinetic + potential
    fade = total / (total + OUT_OF_PLANE_FADE_RAD**2)
    return gain_mps * fade * (kinetic - potential) / np.maximum(total, 1e-300)


def length_cap_rate_mps(reel_length_m, rate_mps, length_min_m, length_max_m, accel_max_mps2,
                        margin_m: float = LENGTH_MARGIN_M):
    """rate_mps capped so that the reel stops margin_m inside its length limits: at most
    sqrt(2 (a_max / 2) d) and d / CAP_APPROACH_S, d the room left (module docstring, 5.), so
    that its deceleration fades out. Floats or numpy arrays."""
    room_out = np.maximum(0.0, length_max_m - margin_m - reel_length_m)
    room_in = np.maximum(0.0, reel_length_m - margin_m - length_min_m)
    out = np.minimum(np.sqrt(accel_max_mps2 * room_out), room_out / CAP_APPROACH_S)
    inward = -np.minimum(np.sqrt(accel_max_mps2 * room_in), room_in / CAP_APPROACH_S)
    return np.minimum(np.maximum(rate_mps, inward), out)


@dataclass
class TautSwingController:
    """The taut-tether law with the swing law's hold latch: the interface of
    mission.swing.SwingController (command, reset, holding, enabled) plus the inputs it reads
    (TautInputs). from_config(cfg, machine) takes every gain and limit from a MissionConfig."""

    lambda_m: float
    target_amplitude_rad: float
    rate_limit_mps: float
    accel_limit_mps2: float
    capsule_mass_kg: float
    density_kg_m: float
    tension_floor_n: float  # tension_min_n + taut_tension_margin_n
    out_of_plane_gain_mps: float
    final_reel_in_mps: float
    payout_bias_mps: float
    length_min_m: float
    length_max_m: float
    control_period_s: float
    sampled = True  # command takes SampledInputs (mission.rules: a sampled law)
    enabled: bool = True
    guarding: bool = False  # the tension guard cut the last command
    _last: tuple[float, float] | None = None  # (time, reel rate) of the last sample
    _accel: float = 0.0  # the reel acceleration of the last command [m/s^2]
    machine: object = field(default=None, kw_only=True, repr=False)  # the hold latch's

    def __post_init__(self):
        machine_required("TautSwingController", self.machine)

    @property
    def holding(self) -> bool:
        """The hold latch (the machine's: MissionMachine.holding)."""
        return self.machine.holding

    @classmethod
    def from_config(cls, cfg, machine) -> TautSwingController:
        return cls(cfg.lambda_m, cfg.target_amplitude_rad, cfg.reel_rate_max_mps,
                   cfg.reel_accel_max_mps2, cfg.capsule_mass_kg,
                   cfg.tether_linear_density_kg_m if cfg.model == "beads" else 0.0,
                   cfg.tension_min_n + cfg.taut_tension_margin_n, cfg.taut_out_of_plane_gain_mps,
                   cfg.taut_final_reel_in_mps, cfg.taut_payout_bias_mps, cfg.reel_length_min_m,
                   cfg.reel_length_max_m, 1.0 / cfg.control_rate_hz, machine=machine)

    def command(self, alpha_rate: float, amplitude_rad: float, reached: bool | None = None,
                inputs: TautInputs | None = None) -> tuple[bool, float]:
        """(hold, reel_rate_mps) answering one sample. Without inputs: the swing law with its
        latch (mission.swing.SwingController's answer)."""
        if (hold_reached(amplitude_rad, self.target_amplitude_rad) if reached is None
                else reached):
            self.machine.latch_hold()
        if not self.enabled:
            return True, 0.0
        if inputs is None:
            return (True, 0.0) if self.holding else (
                False, swing_law_rate_mps(alpha_rate, self.lambda_m, self.rate_limit_mps))
        x = inputs
        if self.holding:  # the final swing: hold, then reel in toward the vertical
            target = (-min(self.final_reel_in_mps, RATE_SHARE * self.rate_limit_mps)
                      if x.alpha * x.alpha_rate < 0.0 else 0.0)
        else:
            target = (swing_law_rate_mps(alpha_rate, self.lambda_m, self.rate_limit_mps)
                      + self.payout_bias_mps)
            if x.beta is not None and x.beta_rate is not None and self.out_of_plane_gain_mps:
                w2 = out_of_plane_frequency_sq(x.n2, x.theta_dot, x.alpha, x.alpha_rate)
                target += float(out_of_plane_rate_mps(x.beta, x.beta_rate, w2,
                                                      self.out_of_plane_gain_mps))
            limit = RATE_SHARE * self.rate_limit_mps
            target = max(-limit, min(limit, target))
        target = float(length_cap_rate_mps(x.reel_length_m, target, self.length_min_m,
                                           self.length_max_m, self.accel_limit_mps2))
        rate = self._guarded(target, x)
        if self.holding and rate == 0.0 and not self.guarding:
            return True, 0.0
        return False, rate

    def _guarded(self, target: float, x: TautInputs) -> float:
        """target with the reel acceleration capped by the tension guard (module docstring)."""
        dt = self.control_period_s
        if self._last is not None and x.time_s > self._last[0]:
            dt = x.time_s - self._last[0]
        self._last = (x.time_s, x.reel_rate_mps)
        accel_now = self._accel  # the last command's (a measured one would be the encoder's
        # rate noise over one period: 0.05 m/s^2 at 5 mm/s)
        a_max = self.accel_limit_mps2
        allowed = guard_accel_mps2(self.capsule_mass_kg, self.density_kg_m, x.n2, x.theta_dot,
                                   x.alpha, x.alpha_rate, x.reel_length_m, self.tension_floor_n,
                                   a_max)
        if x.tension_n is not None and math.isfinite(x.tension_n):
            moving = self.capsule_mass_kg + self.density_kg_m * x.reel_length_m
            allowed = min(allowed, accel_now + (x.tension_n - self.tension_floor_n) / moving)
        wanted = (target - x.reel_rate_mps) / max(dt, TRACKING_S)
        self.guarding = wanted > allowed
        accel = min(wanted, allowed)
        step = a_max * dt / JERK_TIME_S  # the jerk limit (JERK_TIME_S)
        accel = max(-a_max, accel_now - step, min(a_max, accel_now + step, accel))
        # the rate limit approached as the law's rates are, even when the guard pushes: an
        # acceleration ended at once by the limit drops the tension by (m_c + rho l) a
        limit = RATE_SHARE * self.rate_limit_mps
        accel = min(max(accel, (-limit - x.reel_rate_mps) / TRACKING_S),
                    (limit - x.reel_rate_mps) / TRACKING_S)
        self._accel = accel
        return x.reel_rate_mps + accel * dt

    def reset(self) -> None:
        self.machine.unlatch_hold()
        self.guarding = False
        self._last = None
        self._accel = 0.0


class TautSwingLaw:
    """The registry's entry (mission.rules.register_control_law): a sampled law, flown by its
    controller at the control period (flight.simulate: a zero-order hold on model beads); no
    continuous-time form (flight.simulate on the other models refuses it:
    mission.rules.refuse_sampled_law; flight.batch flies only the swing law)."""

    name = "taut_swing"
    sampled = True

    @staticmethod
    def controller(cfg, machine) -> TautSwingController:
        return TautSwingController.from_config(cfg, machine)


_rules.register_control_law(TautSwingLaw())
