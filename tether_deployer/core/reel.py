"""A reel with rate, acceleration and length limits, driven by a zero-order-hold command.

The reel pays tether out (positive rate) or reels it in (negative rate). Its input is a commanded
rate held constant between commands (zero-order hold, as a reel driver receives it from a
controller running at a fixed rate). The reel's own rate follows the command as fast as its
acceleration limit allows: it ramps at +-accel_max toward the (rate-limited) target and then stays
there. In hold mode the target is zero and the reel brakes at its deceleration limit, exactly the
profile of braking_rate_mps from the rate it had when the hold began.

Length limits: the reel never leaves [length_min, length_max]. Moving toward a limit its rate is
capped at sqrt(2 a d) (d the distance left), the rate from which it can still stop at the limit
at its deceleration limit; a last end stop clips the final interval so the length lands exactly on
the limit.

advance(h, length) integrates the reel over an interval h and returns the mean rate over the
interval (the constant rate that gives the exact change of length: what a fixed-step integrator
holds over its substep), the rate at the end, the mean acceleration, and which limits acted.
Everything is SI and plain floats; nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

MODE_RATE = 0  # follow the commanded rate (the values of ReelCommand.MODE_RATE, _HOLD, _BRAKE)
MODE_HOLD = 1  # brake to zero at the deceleration limit and stay at zero
MODE_BRAKE = 2  # passive: the tether slips off against a friction brake of a commanded force


def braking_rate_mps(initial_rate_mps: float, decel_max_mps2: float, elapsed_s: float) -> float:
    """Reel rate while the brake stops it at its deceleration limit, starting from initial_rate."""
    remaining = abs(initial_rate_mps) - decel_max_mps2 * max(0.0, elapsed_s)
    return math.copysign(remaining, initial_rate_mps) if remaining > 0.0 else 0.0


@dataclass(frozen=True)
class ReelLimits:
    """Reel limits: rate_max_mps [m/s], accel_max_mps2 [m/s^2] (also the brake's deceleration),
    length_min_m and length_max_m [m]."""

    rate_max_mps: float
    accel_max_mps2: float
    length_min_m: float
    length_max_m: float

    def __post_init__(self) -> None:
        for name in ("rate_max_mps", "accel_max_mps2", "length_min_m", "length_max_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name}: must be finite and > 0, got {value!r}")
        if not self.length_max_m > self.length_min_m:
            raise ValueError(f"length_max_m: must be > length_min_m, got {self.length_max_m}")

    @classmethod
    def from_config(cls, cfg) -> ReelLimits:
        """The limits of a MissionConfig (its keys: LIMIT_KEYS)."""
        return cls(cfg.reel_rate_max_mps, cfg.reel_accel_max_mps2, cfg.reel_length_min_m,
                   cfg.reel_length_max_m)


# The MissionConfig keys ReelLimits.from_config reads (a change of one makes new limits)
LIMIT_KEYS = frozenset(("reel_rate_max_mps", "reel_accel_max_mps2", "reel_length_min_m",
                        "reel_length_max_m"))


class ReelStep(NamedTuple):
    """What the reel did over one interval of advance() (a tuple: made once per RK4 substep)."""

    rate_mps: float  # mean rate over the interval [m/s]: length change / h
    rate_end_mps: float  # rate at the end of the interval [m/s]
    accel_mps2: float  # mean acceleration over the interval [m/s^2]
    rate_limited: bool  # the command exceeded +-rate_max and was clamped
    accel_limited: bool  # the target rate was not reached by the end of the interval
    length_limited: bool  # a length limit capped the rate

    @property
    def saturated(self) -> bool:
        return self.rate_limited or self.accel_limited or self.length_limited


_new_tuple = tuple.__new__


def _ramp(v0: float, target: float, accel: float, h: float) -> tuple[float, float, bool]:
    """(mean rate, end rate, target not reached) ramping from v0 toward target at |accel|."""
    dv = target - v0
    if dv == 0.0:
        return v0, v0, False
    t_reach = abs(dv) / accel
    if t_reach >= h:
        v1 = v0 + math.copysign(accel * h, dv)
        return 0.5 * (v0 + v1), v1, t_reach > h
    mean = (0.5 * (v0 + target) * t_reach + target * (h - t_reach)) / h
    return mean, target, False


class Reel:
    """Reel state: its rate, the held command and the mode. See the module docstring."""

    __slots__ = ("limits", "rate_mps", "mode", "command_mps", "hold_rate_mps", "hold_elapsed_s",
                 "command_rate_limited", "brake_force_n")

    def __init__(self, limits: ReelLimits, rate_mps: float = 0.0):
        self.limits = limits
        self.rate_mps = float(rate_mps)
        self.mode = MODE_RATE
        self.command_mps = 0.0
        self.hold_rate_mps = 0.0
        self.hold_elapsed_s = 0.0
        self.command_rate_limited = False
        self.brake_force_n = 0.0

    def copy(self) -> Reel:
        other = Reel(self.limits, self.rate_mps)
        other.mode, other.command_mps = self.mode, self.command_mps
        other.hold_rate_mps, other.hold_elapsed_s = self.hold_rate_mps, self.hold_elapsed_s
        other.command_rate_limited = self.command_rate_limited
        other.brake_force_n = self.brake_force_n
        return other

    def command(self, rate_mps: float) -> bool:
        """Set the commanded rate (held until the next command); True if it had to be clamped.

        A non-finite command is refused (ValueError): a driver must never turn NaN into motion.
        """
        if not math.isfinite(rate_mps):
            raise ValueError(f"reel command must be finite, got {rate_mps}")
        limit = self.limits.rate_max_mps
        rate_mps = float(rate_mps)
        clamped = limit if rate_mps > limit else -limit if rate_mps < -limit else rate_mps
        self.mode = MODE_RATE
        self.command_mps = clamped
        self.command_rate_limited = clamped != rate_mps
        return self.command_rate_limited

    def hold(self) -> None:
        """Brake to zero at the deceleration limit (from the current rate) and stay there."""
        if self.mode != MODE_HOLD:
            self.mode = MODE_HOLD
            self.hold_rate_mps = self.rate_mps
            self.hold_elapsed_s = 0.0
        self.command_mps = 0.0
        self.command_rate_limited = False

    def brake(self, force_n: float) -> None:
        """Let the tether slip off against a friction brake of force_n [N] (MODE_BRAKE): the
        motor is idle, the payout rate comes from the tension (FullDynamics.brake_payout_rate_mps,
        integrated by the plant). A non-finite or negative force is refused (ValueError)."""
        if not (math.isfinite(force_n) and force_n >= 0.0):
            raise ValueError(f"brake force must be finite and >= 0, got {force_n}")
        self.mode = MODE_BRAKE
        self.brake_force_n = float(force_n)
        self.command_mps = 0.0
        self.command_rate_limited = False

    @property
    def braking(self) -> bool:
        return self.mode == MODE_BRAKE

    @property
    def holding(self) -> bool:
        return self.mode == MODE_HOLD

    def advance(self, h: float, length_m: float) -> ReelStep:
        """Run the reel for h seconds from reel length length_m; updates the reel's rate.
        Rate and hold modes only: in MODE_BRAKE the plant integrates the payout itself."""
        if self.mode == MODE_BRAKE:
            raise RuntimeError("Reel.advance: in MODE_BRAKE the payout is state-dependent")
        lim = self.limits
        a = lim.accel_max_mps2
        v0 = self.rate_mps
        rate_limited = accel_limited = length_limited = False
        if self.mode == MODE_HOLD:
            # The brake: braking_rate_mps from the current rate (the same as braking from
            # the rate at the start of the hold, hold_elapsed_s ago, unless an end stop acted).
            v1 = braking_rate_mps(v0, a, h)
            stop = abs(v0) / a  # time left to rest from v0
            mean = 0.5 * (v0 + v1) if stop >= h else 0.5 * v0 * stop / h
            self.hold_elapsed_s += h
        else:
            target = self.command_mps
            rate_limited = self.command_rate_limited
            # Cap the target so that the reel can still stop at a length limit (only the limit
            # it moves toward can cap it).
            if target > 0.0:
                cap_out = math.sqrt(2.0 * a * max(0.0, lim.length_max_m - length_m))
                if target > cap_out:
                    target, length_limited = cap_out, True
            elif target < 0.0:
                cap_in = -math.sqrt(2.0 * a * max(0.0, length_m - lim.length_min_m))
                if target < cap_in:
                    target, length_limited = cap_in, True
            mean, v1, accel_limited = _ramp(v0, target, a, h)
        # End stop: never cross a length limit within the interval. A reel already beyond a
        # limit (the limit was moved past it) is not pulled back onto it: its target is capped
        # at rest above, so it stops at its acceleration limit instead of jumping.
        new_length = length_m + mean * h
        if new_length > lim.length_max_m >= length_m:
            mean, v1, length_limited = (lim.length_max_m - length_m) / h, 0.0, True
        elif new_length < lim.length_min_m <= length_m:
            mean, v1, length_limited = (lim.length_min_m - length_m) / h, 0.0, True
        self.rate_mps = v1
        # tuple.__new__ is what ReelStep(...) calls, without its Python-level __new__ (one per
        # RK4 substep)
        return _new_tuple(ReelStep, (mean, v1, (v1 - v0) / h, rate_limited, accel_limited,
                                     length_limited))
