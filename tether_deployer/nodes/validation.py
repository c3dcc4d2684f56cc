"""The checks of received messages: is a TetherState (or any message's floats) possible at all.

Every node refuses what it cannot act on safely without dying: a sample that is not finite or
outside the physically possible range of its field is counted, logged and reported in the
node's diagnostics, and never reaches the mission's rules (mission/). check_state runs on
every state in every node, so its common case is written out for speed; STATE_BOUNDS is the
table it is checked against.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from ..core.averaging import amplitude_estimate_rad
from ..core.gravity import j2_radius_departure_m
from ..mission.evidence import Sample
from .topics import ORBITAL_FRAME

# (field, low, high): the physically possible range of each TetherState number. A sample outside
# it, or not finite, is refused by every node that receives it (counted, logged, in diagnostics).
STATE_BOUNDS = (
    ("alpha_rad", -math.pi, math.pi),
    ("alpha_rate_rad_s", -0.1, 0.1),          # libration rates are ~1e-3 rad/s
    ("length_m", 0.0, 1.0e7),
    ("length_rate_mps", -1.0e3, 1.0e3),
    ("reel_length_m", 0.0, 1.0e7),
    ("reel_rate_mps", -1.0e3, 1.0e3),
    ("tension_n", 0.0, 1.0e7),
    ("true_anomaly_rad", -1.0e9, 1.0e9),
    ("true_anomaly_rate_rad_s", 0.0, 0.01),
    ("orbit_radius_m", 6.0e6, 1.0e9),
    ("amplitude_estimate_rad", 0.0, math.pi),
    ("out_of_plane_rad", -0.5 * math.pi, 0.5 * math.pi),
    ("out_of_plane_rate_rad_s", -0.1, 0.1),   # as alpha_rate
)


def check_state(m) -> str | None:
    """None if this TetherState is finite and physically possible, else the reason (one line)."""
    # Fast path (every state, every node): STATE_BOUNDS written out; False for any NaN.
    if (-3.141592653589793 <= m.alpha_rad <= 3.141592653589793
            and -0.1 <= m.alpha_rate_rad_s <= 0.1 and 0.0 <= m.length_m <= 1.0e7
            and -1.0e3 <= m.length_rate_mps <= 1.0e3 and 0.0 <= m.reel_length_m <= 1.0e7
            and -1.0e3 <= m.reel_rate_mps <= 1.0e3 and 0.0 <= m.tension_n <= 1.0e7
            and -1.0e9 <= m.true_anomaly_rad <= 1.0e9
            and 0.0 <= m.true_anomaly_rate_rad_s <= 0.01
            and 6.0e6 <= m.orbit_radius_m <= 1.0e9
            and 0.0 <= m.amplitude_estimate_rad <= 3.141592653589793
            and -1.5707963267948966 <= m.out_of_plane_rad <= 1.5707963267948966
            and -0.1 <= m.out_of_plane_rate_rad_s <= 0.1):
        return None
    return _state_fault(m)


def _state_fault(msg) -> str | None:
    for name, low, high in STATE_BOUNDS:
        value = getattr(msg, name)
        if not low <= value <= high:  # False for NaN too
            if not math.isfinite(value):
                return f"{name} not finite ({value})"
            return f"{name} = {value:g} outside [{low:g}, {high:g}]"
    return None


def check_finite(msg, names: Iterable[str]) -> str | None:
    """None if these float fields of msg are all finite, else the reason."""
    for name in names:
        value = getattr(msg, name)
        if not math.isfinite(value):
            return f"{name} not finite ({value})"
    return None


def state_evidence(m, orbit, frames=(ORBITAL_FRAME,), j2: bool = False
                   ) -> tuple[Sample, str | None]:
    """The state as mission.evidence sees it, and why it cannot be evidence at all (None if it
    can): check_state, the plant's frame (a replay marks its states), an orbit radius that is
    the orbit's at the state's true anomaly, and an amplitude estimate that is the one of its
    own alpha and alpha_rate (so a forged amplitude cannot arm anything). The sample carries the
    amplitude computed here. frames: the frame ids taken (a controller may be told to take a
    replay's, topics.REPLAY_FRAME; the release logic never is). j2: the plant flies the mother
    in J2 (gravity exact_j2), whose radius departs from the conic's by up to
    core.gravity.j2_radius_departure_m; otherwise the radius must be the conic's to 1e-6."""
    stamp = m.header.stamp
    alpha, rate = m.alpha_rad, m.alpha_rate_rad_s
    reason = check_state(m)
    amplitude = 0.0
    if reason is None:
        radius, expected = m.orbit_radius_m, orbit.radius_m(m.true_anomaly_rad)
        amplitude = amplitude_estimate_rad(alpha, rate, radius, orbit.mu_m3_s2)
        if m.header.frame_id not in frames:
            reason = (f"frame_id {m.header.frame_id!r} is not the plant's {ORBITAL_FRAME!r} "
                      "(replayed?)")
        elif abs(radius - expected) > 1e-6 * radius + (
                j2_radius_departure_m(expected) if j2 else 0.0):
            reason = (f"orbit_radius_m {radius:.1f} is not the orbit's {expected:.1f} at the "
                      "true anomaly")
        elif abs(amplitude - m.amplitude_estimate_rad) > 1e-9:
            reason = (f"amplitude_estimate_rad {m.amplitude_estimate_rad:.9f} is not "
                      f"{amplitude:.9f} of its alpha and alpha_rate")
    # tuple.__new__: what Sample(...) calls, without its Python-level __new__ (every state)
    sample = _new_tuple(Sample, (m.step, stamp.sec + stamp.nanosec * 1e-9, alpha, rate,
                                 amplitude, m.capsule_attached))
    return sample, reason


_new_tuple = tuple.__new__
