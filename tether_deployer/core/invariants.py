"""The plant's own state checked every step: a state no reel and no tether can be in stops the
plant (nodes.plant: it stops stepping, holds the reel and reports; flight.plant: the mission ends
with STATUS_INVALID_STATE) instead of running on with it.

The invariants:
- everything finite (the integrated state and the outputs derived from it);
- the tether's stretched length is positive;
- the reel length is within the reel's length limits [length_min_m, length_max_m] widened by
  LENGTH_MARGIN_M on each side: the reel model never leaves them (its end stops clip onto them)
  and the measured reel (reel_source 'joint_states') is refused beyond them plus its position
  tolerance, so the margin (at least that tolerance) only covers rounding and quantization.
  Limits moved at run time past the reel leave it where it stopped (core.reel): the bounds are
  the widest the mission has had (LengthEnvelope).
Pure: plain floats, no ROS.
"""

from __future__ import annotations

import math

LENGTH_MARGIN_M = 1.0  # on each side of the reel's length limits [m]


class LengthEnvelope:
    """The widest [length_min_m, length_max_m] of every ReelLimits it has been shown."""

    def __init__(self, limits):
        self.limits = limits
        self.min_m, self.max_m = limits.length_min_m, limits.length_max_m

    def update(self, limits) -> None:
        if limits is not self.limits:
            self.limits = limits
            self.min_m = min(self.min_m, limits.length_min_m)
            self.max_m = max(self.max_m, limits.length_max_m)


def state_violation(length_m: float, reel_length_m: float, values, min_m: float, max_m: float,
                    margin_m: float = LENGTH_MARGIN_M) -> str | None:
    """None if the state is possible, else why not (one line). length_m: the tether's stretched
    length; reel_length_m: the reel's; values: every other number of the state (the state
    vector, rates, tension...); [min_m, max_m]: the reel's length limits, margin_m beyond."""
    total = sum(values, 0.0)  # a NaN or an infinity anywhere (or an overflow) shows in it
    if not (math.isfinite(total) and math.isfinite(length_m) and math.isfinite(reel_length_m)):
        bad = [i for i, v in enumerate(values) if not math.isfinite(v)]
        return (f"state not finite (length {length_m} m, reel length {reel_length_m} m, "
                f"values at {bad})")
    if not length_m > 0.0:
        return f"tether length {length_m:.6g} m not positive"
    if not min_m - margin_m <= reel_length_m <= max_m + margin_m:
        return (f"reel length {reel_length_m:.6g} m outside the reel's [{min_m:g}, {max_m:g}] m "
                f"(margin {margin_m:g} m)")
    return None
