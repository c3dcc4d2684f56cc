"""The reel's measured motion as the plant takes it: which /joint_states samples count, and the
reel length and rate the plant steps with (reel_source 'joint_states', docs/hil.md).

A sample (stamp, length l [m], rate v [m/s], from the reel's joint) counts only if:
- its numbers are finite;
- its stamp is newer than the last accepted one (the same stamp again is a duplicate: ignored,
  not a fault) and not more than max_lead_s ahead of the plant's clock;
- the rate is within the reel's rate limit (times RATE_MARGIN), the length within the reel's
  length limits (plus the position tolerance);
- it continues the last ACCEPTED sample as the reel can move: between two samples dt apart the
  rate changes by at most ACCEL_MARGIN * accel_max * dt, the length moves by the trapezoid of
  the two rates within ACCEL_MARGIN * accel_max * dt^2 / 2 plus the position tolerance (the
  encoder's quantization, jitter), and by no more than the reel can cover in dt from either
  rate at RATE_MARGIN * rate_max and ACCEL_MARGIN * accel_max (reach_m; this bounds a long gap,
  where the trapezoid's dt^2 alone would allow kilometres). The margins cover a motor that a
  tension above its torque limit back-drives;
- it comes from the source the stream is bound to: a sample carries its publisher's
  publication sequence number (rmw message info) and must be newer than the last accepted
  one's; a lower or equal number is another publisher's (refused as 'source'), so a second
  publisher on /joint_states cannot interleave its samples with the driver's. Without sequence
  numbers (an rmw that has none) nothing tells two publishers apart: while more than one is
  counted every sample is refused ('publishers').
A refused sample moves nothing, however many follow it that continue it: the stream never
re-anchors onto a position the reel could not have reached from the last accepted sample.
After a loss of the feedback (lose(): the plant saw no accepted sample for its timeout) the
next sample that the reel could have reached in the gap re-anchors the stream (ANCHORED,
counted in `reanchors`) and binds it to that sample's publisher (a restarted driver numbers
its samples from 1 again).

estimate(t) gives the reel length and rate at the plant's time t from the accepted samples:
interpolated between the two that bracket t, or extrapolated from the newest with its rate for
at most max_extrapolation_s and held from there (zero-order hold: max_extrapolation_s = 0).
"""

from __future__ import annotations

import math
from collections import deque
from typing import NamedTuple

from .evidence import STAMP_TOLERANCE_NS

ACCEL_MARGIN = 2.0
RATE_MARGIN = 1.05

ACCEPTED = "accepted"
DUPLICATE = "duplicate"
REFUSED = "refused"
ANCHORED = "anchored"  # the first sample, or a re-anchor after a loss
REFUSAL_KINDS = ("not_finite", "source", "publishers", "stamp", "range", "implausible")


class ReelSample(NamedTuple):
    stamp_ns: int
    length_m: float
    rate_mps: float


class ReelFeedback:
    """The accepted samples and the checks (see the module docstring). limits: core.reel
    ReelLimits; position_tolerance_m: on the length (at least two encoder counts);
    max_lead_s: how far a sample's stamp may be ahead of the plant's clock (one control
    period: the lockstep sample answering a command is stamped at the end of the step)."""

    def __init__(self, limits, position_tolerance_m: float, max_lead_s: float,
                 history: int = 8):
        self.limits = limits
        self.position_tolerance_m = position_tolerance_m
        self.max_lead_ns = round(max_lead_s * 1e9) + STAMP_TOLERANCE_NS
        self.samples: deque[ReelSample] = deque(maxlen=max(2, history))
        self.sequence: int | None = None  # the bound publisher's newest accepted sample's
        self.lost = False  # lose() was called: the next sample re-anchors (within the gap)
        self.accepted = 0
        self.duplicates = 0
        self.refused: dict[str, int] = {kind: 0 for kind in REFUSAL_KINDS}
        self.reanchors = 0
        self.last_reason = ""

    @property
    def newest(self) -> ReelSample | None:
        return self.samples[-1] if self.samples else None

    def _refuse(self, kind: str, reason: str) -> tuple:
        self.refused[kind] += 1
        self.last_reason = reason
        return REFUSED, reason

    def lose(self) -> None:
        """The feedback is lost (no accepted sample for the plant's timeout): the next sample
        the reel could have reached in the gap re-anchors the stream and binds its publisher."""
        self.lost = True

    def reach_m(self, rate_mps: float, dt_s: float) -> float:
        """The farthest the reel can pay out in dt_s from rate_mps (at most RATE_MARGIN *
        rate_max, accelerating at ACCEL_MARGIN * accel_max); reach_m(-v, dt) is the farthest it
        can reel in from v. The same bounds the motion that ends at rate_mps (time reversed)."""
        v_max = RATE_MARGIN * self.limits.rate_max_mps
        a_max = ACCEL_MARGIN * self.limits.accel_max_mps2
        v0 = min(rate_mps, v_max)
        t_top = (v_max - v0) / a_max
        if t_top >= dt_s:
            return v0 * dt_s + 0.5 * a_max * dt_s * dt_s
        return v_max * dt_s - 0.5 * (v_max - v0) ** 2 / a_max

    def implausible(self, before: ReelSample, after: ReelSample) -> str | None:
        """None if the reel can move from before to after, else why not."""
        dt = (after.stamp_ns - before.stamp_ns) * 1e-9
        a_max = ACCEL_MARGIN * self.limits.accel_max_mps2
        d_rate = abs(after.rate_mps - before.rate_mps)
        if d_rate > a_max * dt + 1e-9:
            return f"rate jumps by {d_rate:.4g} m/s in {dt:.4g} s (at most {a_max * dt:.4g})"
        miss = abs(after.length_m - before.length_m
                   - 0.5 * (before.rate_mps + after.rate_mps) * dt)
        bound = 0.5 * a_max * dt * dt + self.position_tolerance_m
        if miss > bound:
            return (f"length moves {after.length_m - before.length_m:.4g} m in {dt:.4g} s, "
                    f"{miss:.4g} m off what its rates allow (at most {bound:.4g})")
        moved = after.length_m - before.length_m
        out = min(self.reach_m(before.rate_mps, dt), self.reach_m(after.rate_mps, dt))
        back = min(self.reach_m(-before.rate_mps, dt), self.reach_m(-after.rate_mps, dt))
        if not -back - self.position_tolerance_m <= moved <= out + self.position_tolerance_m:
            return (f"length moves {moved:.4g} m in {dt:.4g} s, beyond the reel's reach "
                    f"[{-back:.4g}, {out:.4g}] m at its rate and acceleration limits")
        return None

    def offer(self, sample: ReelSample, now_ns: int, sequence: int | None = None,
              publishers: int = 1) -> tuple[str, str]:
        """(ACCEPTED | ANCHORED | DUPLICATE | REFUSED, reason) for one sample at the plant's
        time now_ns. sequence: its publisher's publication sequence number (None: not known);
        publishers: how many publishers the topic has (counted by the node)."""
        stamp, length, rate = sample
        if not (math.isfinite(length) and math.isfinite(rate)):
            return self._refuse("not_finite", f"length {length} / rate {rate} not finite")
        if sequence is None:
            if publishers > 1:
                return self._refuse("publishers", f"{publishers} publishers and no sequence "
                                                  "numbers: whose sample is whose is unknown")
        elif self.sequence is not None and not self.lost and sequence <= self.sequence:
            return self._refuse("source", f"publication sequence {sequence} after "
                                          f"{self.sequence}: another publisher's sample")
        newest = self.newest
        if newest is not None and stamp == newest.stamp_ns:
            if length == newest.length_m and rate == newest.rate_mps:
                self.duplicates += 1
                return DUPLICATE, ""
            return self._refuse("stamp", f"stamp {stamp * 1e-9:.6f} s again with other values")
        if newest is not None and stamp < newest.stamp_ns:
            return self._refuse("stamp", f"stamp {stamp * 1e-9:.6f} s before the last "
                                         f"{newest.stamp_ns * 1e-9:.6f} s")
        if stamp > now_ns + self.max_lead_ns:
            return self._refuse("stamp", f"stamp {stamp * 1e-9:.6f} s ahead of the plant's "
                                         f"{now_ns * 1e-9:.6f} s")
        lim, tol = self.limits, self.position_tolerance_m
        if abs(rate) > RATE_MARGIN * lim.rate_max_mps:
            return self._refuse("range", f"rate {rate:.4g} m/s beyond the reel's limit "
                                         f"{lim.rate_max_mps:g}")
        if not lim.length_min_m - tol <= length <= lim.length_max_m + tol:
            return self._refuse("range", f"length {length:.4f} m outside the reel's "
                                         f"[{lim.length_min_m:g}, {lim.length_max_m:g}] m")
        if newest is None:
            return self._accept(sample, ANCHORED, sequence)
        why = self.implausible(newest, sample)
        if why is not None:
            return self._refuse("implausible", why)
        if self.lost:
            self.reanchors += 1
            return self._accept(sample, ANCHORED, sequence)
        return self._accept(sample, ACCEPTED, sequence)

    def _accept(self, sample: ReelSample, kind: str, sequence: int | None) -> tuple[str, str]:
        self.samples.append(sample)
        if sequence is not None or self.lost:  # (re)bound to this sample's publisher
            self.sequence = sequence
        self.lost = False
        self.accepted += 1
        return kind, ""

    def at(self, stamp_ns: int) -> ReelSample | None:
        """The accepted sample with this stamp (within STAMP_TOLERANCE_NS), if any."""
        for s in reversed(self.samples):
            if abs(s.stamp_ns - stamp_ns) <= STAMP_TOLERANCE_NS:
                return s
            if s.stamp_ns < stamp_ns:
                break
        return None

    def estimate(self, t_ns: int, max_extrapolation_s: float) -> tuple[float, float] | None:
        """(length, rate) at t_ns (see the module docstring), None before the first sample."""
        samples = self.samples
        if not samples:
            return None
        newest = samples[-1]
        if t_ns >= newest.stamp_ns:
            ahead = min((t_ns - newest.stamp_ns) * 1e-9, max_extrapolation_s)
            return newest.length_m + newest.rate_mps * ahead, newest.rate_mps
        after = newest
        for before in reversed(samples):
            if before.stamp_ns <= t_ns:
                w = (t_ns - before.stamp_ns) / (after.stamp_ns - before.stamp_ns)
                return (before.length_m + w * (after.length_m - before.length_m),
                        before.rate_mps + w * (after.rate_mps - before.rate_mps))
            after = before
        return samples[0].length_m, samples[0].rate_mps  # older than all kept: the oldest
