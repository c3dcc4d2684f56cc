"""Which tether states count as evidence for the release: valid, in sequence, physically possible.

Every state the release logic acts on may be forged or corrupt. A state counts only if it
continues the last accepted one: its step follows within max_gap_steps, its stamp is its step's
time (the plant stamps state k at k dt), and the motion between the two is one the dynamics
allow. The libration angle obeys (any tether model: the tether's force on the capsule is along
the tether and has no moment about the mother satellite)

    l alpha_ddot = -2 l_dot (alpha_dot + theta_dot) - l theta_ddot - (3/2) n^2 l sin 2 alpha,

so |alpha_ddot| <= 2 (v / l)(|alpha_dot| + theta_dot) + |theta_ddot| + (3/2) n^2 with the
fastest length rate v and the shortest length l the mission allows (EvidenceLimits, with a
factor SAFETY on top). Between two samples dt apart alpha_dot can then change by at most
a_max dt, and alpha by the trapezoid of the two rates within a_max dt^2 / 4 (taken as /2). A
forged amplitude jump, a one-step "crossing" from -0.5 to +0.5 rad or a wrap-around from -3.1 to
+3.1 rad breaks these bounds by orders of magnitude.

No single sample can move the reference for good: a sample out of sequence or off the dynamics
is refused and kept as a candidate only; the stream moves to it (re-anchors) when the next sample
continues it, as a restarted plant's would. A re-anchor is a new start: no crossing is taken
across it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

SAFETY = 2.0  # on the acceleration bound
# The MissionConfig keys EvidenceLimits.from_config reads: a node judging evidence declares them.
EVIDENCE_KEYS = ("control_rate_hz", "orbit_radius_m", "eccentricity", "reel_rate_max_mps",
                 "reel_length_min_m", "deployment", "deploy_start_length_m",
                 "deploy_speed_max_mps")
# How far a stamp may be from the time it stands for (state k at k dt, a sample at its step's
# time): message stamps are whole nanoseconds, k dt is rounded to them. One value for every
# stamp rule in mission/.
STAMP_TOLERANCE_NS = 1000
STAMP_TOLERANCE_S = STAMP_TOLERANCE_NS * 1e-9


class Sample(NamedTuple):
    """What the release rule reads of one tether state (SI)."""

    step: int
    time_s: float
    alpha_rad: float
    alpha_rate_rad_s: float
    amplitude_rad: float
    attached: bool = True


@dataclass(frozen=True)
class EvidenceLimits:
    """The bounds of EvidenceGate. alpha_tolerance_rad and rate_tolerance_rad_s are the
    measurement noise allowed on top of the dynamics (0 for the plant's exact states)."""

    dt_s: float
    length_rate_max_mps: float
    length_min_m: float
    theta_rate_max_rad_s: float
    theta_accel_max_rad_s2: float
    n2_max_rad2_s2: float
    max_gap_steps: int = 3
    alpha_tolerance_rad: float = 0.0
    rate_tolerance_rad_s: float = 0.0

    @classmethod
    def from_config(cls, cfg, max_gap_steps: int = 3, alpha_tolerance_rad: float = 0.0,
                    rate_tolerance_rad_s: float = 0.0) -> EvidenceLimits:
        """The bounds of a MissionConfig's mission: its reel (and deployment) speeds and
        shortest length, and the mother's orbit at perigee (fastest, strongest gradient)."""
        orbit = cfg.orbit
        e = cfg.eccentricity
        r_p = orbit.semi_major_axis_m * (1.0 - e)
        theta_rate = orbit.angular_momentum_m2_s / r_p**2
        r_dot_max = math.sqrt(orbit.mu_m3_s2 / orbit.semi_latus_rectum_m) * e
        speed = cfg.reel_rate_max_mps
        length = cfg.reel_length_min_m
        if cfg.deployment != "none":
            length = min(length, cfg.deploy_start_length_m)
            if cfg.deployment == "dynamic":
                speed = max(speed, cfg.deploy_speed_max_mps)
        # The capsule's distance may move faster than the reel (the tether's stretch) and come
        # closer than the reel length (slack): a factor 2 on each.
        return cls(1.0 / cfg.control_rate_hz, 2.0 * speed, 0.5 * length, theta_rate,
                   2.0 * r_dot_max * theta_rate / r_p, orbit.mu_m3_s2 / r_p**3,
                   max_gap_steps, alpha_tolerance_rad, rate_tolerance_rad_s)

    def accel_max_rad_s2(self, alpha_rate_rad_s: float) -> float:
        """Bound on |alpha_ddot| at this |alpha_dot| (see the module docstring)."""
        slope, floor = self.accel_coefficients
        return floor + slope * abs(alpha_rate_rad_s)

    @property
    def accel_coefficients(self) -> tuple[float, float]:
        """(slope, floor): accel_max_rad_s2(r) = floor + slope |r|."""
        slope = SAFETY * 2.0 * self.length_rate_max_mps / self.length_min_m
        return slope, (slope * self.theta_rate_max_rad_s
                       + SAFETY * (self.theta_accel_max_rad_s2 + 1.5 * self.n2_max_rad2_s2))

    def implausible(self, before: Sample, after: Sample) -> str | None:
        """None if the dynamics allow the motion from before to after, else why not."""
        dt = after.time_s - before.time_s
        r0, r1 = before.alpha_rate_rad_s, after.alpha_rate_rad_s
        a_max = self.accel_max_rad_s2(max(abs(r0), abs(r1)))
        d_rate = abs(r1 - r0)
        if d_rate > a_max * dt + self.rate_tolerance_rad_s:
            return (f"alpha_rate jumps by {d_rate:.3g} rad/s in {dt:.3g} s (at most "
                    f"{a_max * dt:.3g})")
        miss = abs(after.alpha_rad - before.alpha_rad - 0.5 * (r0 + r1) * dt)
        if miss > 0.5 * a_max * dt * dt + self.alpha_tolerance_rad:
            return (f"alpha moves {after.alpha_rad - before.alpha_rad:.3g} rad in {dt:.3g} s, "
                    f"{miss:.3g} rad off what its rates allow")
        return None


ACCEPTED = "accepted"  # continues the last accepted sample
ANCHORED = "anchored"  # a new start (the first sample, or a confirmed re-anchor): no pair
REPEATED = "repeated"  # the same step again (a resend): nothing new
REFUSED = "refused"  # out of sequence, off the dynamics or a stamp that is not its step's


class Verdict(NamedTuple):
    kind: str
    previous: Sample | None = None  # ACCEPTED: the sample it continues
    reason: str = ""  # REFUSED: why


class EvidenceGate:
    """Accepts a stream of tether states one by one (see the module docstring)."""

    def __init__(self, limits: EvidenceLimits):
        self.limits = limits
        self._accel = limits.accel_coefficients
        self.last: Sample | None = None
        self.candidate: Sample | None = None
        self.refused = 0
        self.reanchors = 0

    def reset(self) -> None:
        """Forget the stream (no crossing across the reset)."""
        self.last = self.candidate = None

    def _follows(self, before: Sample, after: Sample) -> str | None:
        gap = after.step - before.step
        if not 1 <= gap <= self.limits.max_gap_steps:
            return f"step {after.step} does not follow step {before.step}"
        if not (before.attached and after.attached):
            return None  # a detached capsule's state is frozen: nothing to check
        return self.limits.implausible(before, after)

    def offer(self, s: Sample) -> Verdict:
        limits = self.limits
        step, time_s = s[0], s[1]
        if abs(time_s - step * limits.dt_s) > STAMP_TOLERANCE_S:
            self.refused += 1
            return Verdict(REFUSED, reason=f"stamp {time_s:.6f} s is not the time of step "
                                           f"{step} ({step * limits.dt_s:.6f} s)")
        last = self.last
        if last is None:
            self.last = s
            return _ANCHORED
        if step == last[0]:
            return _REPEATED
        # The common case first, written out (every state of every mission): the next step,
        # both attached, within the bounds of implausible().
        if step == last[0] + 1 and s[5] and last[5]:
            dt = time_s - last[1]
            r0, r1 = last[3], s[3]
            slope, floor = self._accel
            a_max = floor + slope * max(abs(r0), abs(r1))
            d_rate = r1 - r0
            miss = s[2] - last[2] - 0.5 * (r0 + r1) * dt
            if (abs(d_rate) <= a_max * dt + limits.rate_tolerance_rad_s
                    and abs(miss) <= 0.5 * a_max * dt * dt + limits.alpha_tolerance_rad):
                self.last = s
                self.candidate = None
                return _new_tuple(Verdict, (ACCEPTED, last, ""))
        why = self._follows(last, s)
        if why is None:
            self.last, self.candidate = s, None
            return Verdict(ACCEPTED, last)
        candidate = self.candidate
        if candidate is not None and self._follows(candidate, s) is None:
            self.last, self.candidate = s, None
            self.reanchors += 1
            return _ANCHORED
        self.candidate = s
        self.refused += 1
        return Verdict(REFUSED, reason=why)


_new_tuple = tuple.__new__
_ANCHORED = Verdict(ANCHORED)
_REPEATED = Verdict(REPEATED)
