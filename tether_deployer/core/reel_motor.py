"""A reel motor and its spool, as a reel driver sees them: what `reel_driver` emulates.

Three stages, each optional except the first:

1. The drive's setpoint generator: core.reel.Reel, unchanged. It clamps the commanded rate to
   the rate limit, ramps toward it at the acceleration limit, caps it near the length limits and,
   in hold, brakes at the deceleration limit (core.reel.braking_rate_mps). A command goes in
   after `latency_s` (transport and processing) and a rate below `deadband_mps` is taken as 0
   (the drive's zero-speed window).
2. The velocity loop: the spool's rate follows the setpoint as a first-order lag with time
   constant `time_constant_s` (exactly, for the setpoint's piecewise-linear ramp), within the
   acceleration the motor's torque allows against the tether's pull. The spool's equation,
   positive rate paying out:

       J omega_dot = tau_motor + T r,   |tau_motor| <= torque_max,   a = r omega_dot

   so a lies in [r (T r - torque_max) / J, r (T r + torque_max) / J] (J: the spool and motor
   inertia at the spool, r: the spool radius, T >= 0: the tension). A tension with T r above the
   torque limit pulls tether off the spool whatever the drive wants.
3. The mechanical brake (engaged by the driver's watchdog): the spool decelerates at the
   deceleration limit, as in hold, and stays locked at rest until released; commands are
   ignored while it is engaged.

With no lag and no torque limit (the defaults) stage 2 is the identity: the spool's motion is
core.reel.Reel's, bit for bit, over any sequence of intervals (test_reel_motor checks this). The
length the reel has paid out is integrated exactly (the mean rate over each interval).

The encoder: the spool angle is length / r [rad] (zero at no tether out; a driver adds its own
offset), quantized to `counts_per_rev` counts per revolution (0: ideal), floored as a counter
counts. The velocity reported is the drive's own estimate: the spool's rate, not quantized.

Everything is SI and plain floats; nothing here imports ROS.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

from .reel import Reel, ReelLimits, braking_rate_mps


@dataclass(frozen=True)
class MotorParams:
    """The motor, spool and encoder of a reel (SI). See the module docstring."""

    spool_radius_m: float = 0.1
    time_constant_s: float = 0.0  # velocity loop; 0 = follows the setpoint exactly
    latency_s: float = 0.0  # from a command's arrival to the drive's setpoint
    deadband_mps: float = 0.0  # |command| below this is 0
    counts_per_rev: int = 0  # encoder; 0 = ideal
    torque_max_n_m: float = math.inf  # motor torque limit; inf = none
    inertia_kg_m2: float = 1.0  # spool + motor, at the spool
    max_step_s: float = 1.0e-3  # integration step of the velocity loop (lag or torque limit)

    def __post_init__(self) -> None:
        positive = ("spool_radius_m", "inertia_kg_m2", "max_step_s", "torque_max_n_m")
        for name in positive + ("time_constant_s", "latency_s", "deadband_mps"):
            value = getattr(self, name)
            ok = (isinstance(value, (int, float)) and not math.isnan(value)
                  and (value > 0.0 if name in positive else value >= 0.0)
                  and (math.isfinite(value) or name == "torque_max_n_m"))
            if not ok:
                raise ValueError(f"{name}: must be finite and {'>' if name in positive else '>='}"
                                 f" 0, got {value!r}")
        if not (isinstance(self.counts_per_rev, int) and self.counts_per_rev >= 0):
            raise ValueError(f"counts_per_rev: must be an integer >= 0, got "
                             f"{self.counts_per_rev!r}")

    @property
    def ideal(self) -> bool:
        """No velocity-loop lag and no torque limit: the spool is the setpoint generator."""
        return self.time_constant_s == 0.0 and math.isinf(self.torque_max_n_m)


class MotorStep(NamedTuple):
    """What the spool did over one advance_to (flags: at any time in it)."""

    length_m: float  # paid-out length at the end [m]
    rate_mps: float  # spool rate at the end [m/s]
    accel_limited: bool  # the setpoint ramp was at its acceleration limit
    length_limited: bool  # a length limit capped the rate or stopped the spool
    torque_limited: bool  # the motor's torque could not give the acceleration asked for
    braking: bool  # the brake is engaged


HOLD = None  # a queued hold (a rate otherwise)


class ReelMotor:
    """The reel's state: time, paid-out length, spool rate, queued commands, brake.

    command_rate / command_hold queue a command arriving at model time t_s (it acts at
    t_s + latency_s); advance_to(t_s, tension_n) runs the reel to t_s, applying the commands that
    fall due on the way; engage_brake / release_brake act at once (the driver's own watchdog).
    """

    def __init__(self, limits: ReelLimits, params: MotorParams | None = None,
                 length_m: float = 0.0, t_s: float = 0.0, rate_mps: float = 0.0):
        self.params = params or MotorParams()
        self.setpoint = Reel(limits, rate_mps)
        self.t_s = float(t_s)
        self.length_m = float(length_m)
        self.rate_mps = float(rate_mps)
        self.brake_engaged = False
        self.pending: deque = deque()  # (due time, rate or HOLD), in order of arrival
        self.torque_limited_s = 0.0  # time spent at the torque limit

    @property
    def limits(self) -> ReelLimits:
        return self.setpoint.limits

    @limits.setter
    def limits(self, limits: ReelLimits) -> None:
        self.setpoint.limits = limits

    # -- the encoder -----------------------------------------------------------------------------
    def angle_rad(self) -> float:
        """The spool angle the encoder reads [rad]: length / r, quantized."""
        angle = self.length_m / self.params.spool_radius_m
        cpr = self.params.counts_per_rev
        if cpr:
            quantum = 2.0 * math.pi / cpr
            angle = math.floor(angle / quantum) * quantum
        return angle

    def measured_length_m(self) -> float:
        """The length the encoder reads [m] (angle * r)."""
        return self.angle_rad() * self.params.spool_radius_m

    # -- commands --------------------------------------------------------------------------------
    def command_rate(self, rate_mps: float, t_s: float) -> bool:
        """Queue a rate command arriving at t_s; True if it is beyond the rate limit (it will be
        clamped). A non-finite rate is refused (ValueError), as by core.reel.Reel."""
        if not math.isfinite(rate_mps):
            raise ValueError(f"reel command must be finite, got {rate_mps}")
        if abs(rate_mps) < self.params.deadband_mps:
            rate_mps = 0.0
        self._queue(float(rate_mps), t_s)
        return abs(rate_mps) > self.limits.rate_max_mps

    def command_hold(self, t_s: float) -> None:
        """Queue a hold (brake to rest at the deceleration limit and stay) arriving at t_s."""
        self._queue(HOLD, t_s)

    def _queue(self, value, t_s: float) -> None:
        if self.params.latency_s == 0.0:
            self._apply(value)  # now, whatever the arrival stamp says
        else:
            self.pending.append((max(t_s, self.t_s) + self.params.latency_s, value))

    def _apply(self, value) -> None:
        if self.brake_engaged:
            return  # the brake holds the spool; the driver releases it first
        if value is HOLD:
            self.setpoint.hold()
        else:
            self.setpoint.command(value)

    def engage_brake(self) -> None:
        """The mechanical brake: decelerate at the deceleration limit, then hold at rest."""
        if not self.brake_engaged:
            self.setpoint.rate_mps = self.rate_mps
            self.setpoint.hold()
            self.brake_engaged = True

    def release_brake(self) -> None:
        """Release the brake; the drive starts from the spool's rate, in hold until commanded."""
        if self.brake_engaged:
            self.brake_engaged = False
            self.setpoint.rate_mps = self.rate_mps
            self.setpoint.hold()

    # -- motion --------------------------------------------------------------------------------
    def advance_to(self, t_s: float, tension_n: float = 0.0) -> MotorStep:
        """advance() to the time t_s (no motion if it is not later), ending exactly on it."""
        out = self.advance(t_s - self.t_s, tension_n)
        self.t_s = max(self.t_s, float(t_s))
        return out

    def advance(self, h: float, tension_n: float = 0.0) -> MotorStep:
        """Run the reel for h seconds, applying the commands that fall due on the way, with the
        tether's tension tension_n [N] (constant over the interval; it matters only with a
        torque limit). One interval without a command due is one step of core.reel.Reel."""
        flags = [False, False, False]
        pending = self.pending
        start, done = self.t_s, 0.0
        while done < h:
            if pending and pending[0][0] <= start + done:
                self._apply(pending.popleft()[1])
                continue
            seg = h - done
            if pending and pending[0][0] < start + h:
                seg = min(seg, pending[0][0] - (start + done))
            self._segment(seg, tension_n, flags)
            done = h if seg == h - done else done + seg
        self.t_s = start + max(h, 0.0)
        while pending and pending[0][0] <= self.t_s:  # due now: the next interval starts with it
            self._apply(pending.popleft()[1])
        return MotorStep(self.length_m, self.rate_mps, flags[0], flags[1], flags[2],
                         self.brake_engaged)

    def _segment(self, h: float, tension_n: float, flags: list) -> None:
        p = self.params
        if p.ideal:
            rs = self.setpoint.advance(h, self.length_m)
            self.length_m += rs.rate_mps * h
            self.rate_mps = rs.rate_end_mps
            flags[0] = flags[0] or rs.accel_limited
            flags[1] = flags[1] or rs.length_limited
            return
        if self.brake_engaged or not math.isinf(p.torque_max_n_m):
            self._substeps(h, tension_n, flags)
            return
        # The lag alone: exact over each piece in which the setpoint ramps linearly (up to the
        # time it reaches its target, then constant); max_step_s substeps only where a length
        # cap bends the ramp.
        done = 0.0
        while done < h:
            rest = h - done
            sp = self.setpoint
            piece = rest
            target = 0.0 if sp.holding else sp.command_mps
            t_reach = abs(target - sp.rate_mps) / sp.limits.accel_max_mps2
            if 1.0e-9 < t_reach < piece:
                piece = t_reach
            saved = (sp.copy(), self.length_m, self.rate_mps, list(flags))
            capped = [False, False, False]
            self._substep(piece, tension_n, capped)
            if capped[1] and piece > p.max_step_s:  # a length cap: redo it in small steps
                self.setpoint, self.length_m, self.rate_mps, flags[:] = saved
                self._substeps(piece, tension_n, flags)
            else:
                flags[0] = flags[0] or capped[0]
                flags[1] = flags[1] or capped[1]
            done = h if piece == rest else done + piece

    def _substeps(self, h: float, tension_n: float, flags: list) -> None:
        n = max(1, math.ceil(h / self.params.max_step_s - 1e-9))
        for _ in range(n):
            self._substep(h / n, tension_n, flags)

    def _substep(self, h: float, tension_n: float, flags: list) -> None:
        p = self.params
        lim = self.limits
        v0 = self.rate_mps
        length = self.length_m
        if self.brake_engaged:
            v1 = braking_rate_mps(v0, lim.accel_max_mps2, h)
            stop = abs(v0) / lim.accel_max_mps2
            mean = 0.5 * (v0 + v1) if stop >= h else 0.5 * v0 * stop / h
            self.setpoint.rate_mps = v1
        else:
            u0 = self.setpoint.rate_mps
            rs = self.setpoint.advance(h, length)
            u1 = rs.rate_end_mps
            flags[0] = flags[0] or rs.accel_limited
            flags[1] = flags[1] or rs.length_limited
            tau = p.time_constant_s
            if tau > 0.0:
                # first-order lag, exact for the setpoint's linear ramp u0 -> u1 over h
                s = (u1 - u0) / h
                decay = math.exp(-h / tau)
                c = v0 - u0 + s * tau
                v1 = u1 - s * tau + c * decay
                mean = u0 + 0.5 * s * h - s * tau + c * tau * (1.0 - decay) / h
            else:
                v1, mean = u1, rs.rate_mps
            if not math.isinf(p.torque_max_n_m):
                r, inertia = p.spool_radius_m, p.inertia_kg_m2
                pull = max(0.0, tension_n) * r
                a_lo = r * (pull - p.torque_max_n_m) / inertia
                a_hi = r * (pull + p.torque_max_n_m) / inertia
                a = (v1 - v0) / h
                if not a_lo <= a <= a_hi:
                    a = min(max(a, a_lo), a_hi)
                    v1 = v0 + a * h
                    mean = 0.5 * (v0 + v1)
                    flags[2] = True
                    self.torque_limited_s += h
        # end stops, as in core.reel.Reel
        new_length = length + mean * h
        if new_length > lim.length_max_m >= length:
            mean, v1, flags[1] = (lim.length_max_m - length) / h, 0.0, True
        elif new_length < lim.length_min_m <= length:
            mean, v1, flags[1] = (lim.length_min_m - length) / h, 0.0, True
        self.length_m = length + mean * h
        self.rate_mps = v1
