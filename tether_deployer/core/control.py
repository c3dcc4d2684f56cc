"""The swing law, its hold latch and the release trigger, shared by simulate and the nodes.

Swing law (paper's eq. [1]): dl0/dt = -lambda * dalpha/dt, clamped to the reel's rate limit.
Above the target amplitude the controller stops pumping and holds the length, so that the
swing does not go over the top. The capsule is released at the next crossing of the local
vertical with alpha_dot > 0 (the capsule then moves backwards in the frame, which lowers its
inertial speed: see perigee.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


def swing_law_rate_mps(alpha_rate: float, lambda_m: float, rate_limit_mps: float) -> float:
    """Reel rate [m/s] of the swing law, positive pays out, clamped to +-rate_limit_mps."""
    rate = -lambda_m * alpha_rate
    return (rate_limit_mps if rate > rate_limit_mps else -rate_limit_mps
            if rate < -rate_limit_mps else rate)


def braking_rate_mps(initial_rate_mps: float, decel_max_mps2: float, elapsed_s: float) -> float:
    """Reel rate while the brake stops it at its deceleration limit, starting from initial_rate."""
    remaining = abs(initial_rate_mps) - decel_max_mps2 * max(0.0, elapsed_s)
    return math.copysign(remaining, initial_rate_mps) if remaining > 0.0 else 0.0


def is_release_crossing(alpha_before: float, alpha_after: float, alpha_rate: float) -> bool:
    """True when the tether crosses the local vertical in the direction that slows the capsule."""
    return alpha_before < 0.0 <= alpha_after and alpha_rate > 0.0


@dataclass
class SwingController:
    """Discrete-time swing controller with the hold latch (used by the controller node).

    Once the amplitude estimate reaches target_amplitude_rad the latch holds the reel until
    reset(); while disabled the reel is held too.
    """

    lambda_m: float
    target_amplitude_rad: float
    rate_limit_mps: float
    enabled: bool = True
    holding: bool = False

    def command(self, alpha_rate: float, amplitude_rad: float) -> tuple[bool, float]:
        """(hold, reel_rate_mps) answering one state sample."""
        if amplitude_rad >= self.target_amplitude_rad:
            self.holding = True
        if self.holding or not self.enabled:
            return True, 0.0
        return False, swing_law_rate_mps(alpha_rate, self.lambda_m, self.rate_limit_mps)

    def reset(self) -> None:
        self.holding = False


@dataclass
class ReleaseTrigger:
    """Arms at the target amplitude (or after N complete librations) and fires once at the next
    release crossing of the vertical. Used by the release-logic node on sampled states.

    A complete libration is two turning points (sign changes of alpha_dot).
    """

    target_amplitude_rad: float
    arm_after_librations: int = 0  # 0: arm on amplitude only
    armed: bool = False
    fired: bool = False
    turning_points: int = 0
    _last: tuple[float, float] | None = field(default=None, repr=False)

    def update(self, alpha: float, alpha_rate: float, amplitude_rad: float,
               allow_fire: bool = True) -> bool:
        """Feed one state sample; True exactly once, on the sample where the release fires.

        allow_fire=False: the sample counts (turning points, arming) but a crossing on it does
        not fire (an interlock is open: not permitted by the operator, stale data, a gap). A
        non-finite sample is ignored.
        """
        if self.fired or not (math.isfinite(alpha) and math.isfinite(alpha_rate)
                              and math.isfinite(amplitude_rad)):
            return False
        fire = False
        if self._last is not None:
            last_alpha, last_rate = self._last
            if (last_rate > 0.0) != (alpha_rate > 0.0):
                self.turning_points += 1
            if (allow_fire and self.armed and alpha_rate > 0.0
                    and is_release_crossing(last_alpha, alpha, alpha_rate)):
                fire = True
        # Arming takes effect from the next sample, so a crossing in this very sample never fires
        # on the strength of an amplitude it only just reached.
        if amplitude_rad >= self.target_amplitude_rad or (
                self.arm_after_librations > 0
                and self.turning_points >= 2 * self.arm_after_librations):
            self.armed = True
        self._last = (alpha, alpha_rate)
        if fire:
            self.fired = True
        return fire
