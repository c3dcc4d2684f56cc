"""The actuator's own interlock: the plant releases the capsule only where its own state agrees.

The separation is a pyrotechnic event: the plant (the actuator) trusts no request. It acts on a
Separation only if
- the capsule is attached;
- the request names a state the plant published: its stamp is the time of a step still in the
  plant's history, and its alpha, alpha_rate, length and true anomaly are that state's;
- that state is fresh: at most max_age_steps behind the plant's current step, never ahead (the
  lockstep plant, which releases at the named state, allows as many steps as it keeps states);
- at the state the release happens (the named one in lockstep, the current one in real time)
  the tether is at the vertical, |alpha| <= alpha_tolerance_rad, on the swing that slows the
  capsule, alpha_rate > 0; and so is the named state.
Anything else is refused with the reason; a refusal spends nothing.

The default tolerance, 0.01 rad, is about 4 times the largest |alpha| a sampled crossing can
show in real time: alpha_dot (at most ~2.5e-3 rad/s at the 74.5 deg target) times max_age_steps
(10) control periods of 0.1 s.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .evidence import STAMP_TOLERANCE_NS
from .rules import RELEASE


def step_of_stamp(stamp_ns: int, dt_s: float) -> int | None:
    """The plant step whose time (k dt) the stamp is, to STAMP_TOLERANCE_NS, or None."""
    k = round(stamp_ns * 1e-9 / dt_s)
    return k if abs(round(k * dt_s * 1e9) - stamp_ns) <= STAMP_TOLERANCE_NS else None


class PublishedState(NamedTuple):
    """What the plant published of one state, as the interlock compares it (SI)."""

    step: int
    true_anomaly_rad: float
    alpha_rad: float
    alpha_rate_rad_s: float
    length_m: float


class SeparationRequest(NamedTuple):
    stamp_ns: int
    true_anomaly_rad: float
    alpha_rad: float
    alpha_rate_rad_s: float
    length_m: float


class SeparationInterlock:
    """check() decides on one request; refused counts the refusals."""

    def __init__(self, dt_s: float, alpha_tolerance_rad: float = 0.01, max_age_steps: int = 10):
        self.dt_s = dt_s
        self.alpha_tolerance_rad = alpha_tolerance_rad
        self.max_age_steps = max_age_steps
        self.refused = 0
        self.last_reason = ""

    def check(self, request: SeparationRequest, attached: bool, published,
              current: PublishedState, release_now: bool) -> tuple[int | None, str]:
        """(step to release at, "") or (None, reason). published(step) -> PublishedState or
        None (not in the history); release_now: the release happens at the current state (real
        time), else at the named one (lockstep)."""
        k = step_of_stamp(request.stamp_ns, self.dt_s)
        reason = self._reason(k, request, attached, published, current, release_now)
        if reason:
            self.refused += 1
            self.last_reason = reason
            return None, reason
        return (current.step if release_now else k), ""

    def _reason(self, k, request, attached, published, current, release_now) -> str:
        if not attached:
            return "the capsule is not attached"
        if not all(math.isfinite(v) for v in request[1:]):
            return "a field is not finite"
        if k is None:
            return f"stamp {request.stamp_ns * 1e-9:.6f} s is not the time of a plant step"
        if k > current.step:
            return f"step {k} is in the future (the plant is at step {current.step})"
        if current.step - k > self.max_age_steps:
            return (f"step {k} is {current.step - k} steps old (at most "
                    f"{self.max_age_steps})")
        state = published(k)
        if state is None:
            return f"step {k} is not a state the plant published"
        for name in ("true_anomaly_rad", "alpha_rad", "alpha_rate_rad_s", "length_m"):
            mine, theirs = getattr(state, name), getattr(request, name)
            if not math.isclose(mine, theirs, rel_tol=1e-12, abs_tol=1e-15):
                return (f"{name} {theirs!r} is not the plant's {mine!r} at step {k}: not "
                        "computed from a state it published")
        at_vertical = [("named", state)] + ([("current", current)] if release_now else [])
        for what, s in at_vertical:
            if not s.alpha_rate_rad_s > 0.0:
                return (f"alpha_rate {s.alpha_rate_rad_s:.3g} rad/s <= 0 at the {what} step "
                        f"{s.step} (the swing that raises the capsule)")
            # the vertical is where the release rule crosses it (mission.rules.RELEASE)
            off = abs(s.alpha_rad - RELEASE.CROSSING_RAD)
            if off > self.alpha_tolerance_rad:
                return (f"|alpha| {off:.3g} rad from the release crossing at the {what} step "
                        f"{s.step} is off the vertical (at most {self.alpha_tolerance_rad:g} "
                        "rad)")
        return ""
