"""Turning points of the libration (alpha_dot changes sign) and the count of librations.

A complete libration is two turning points. On samples, a turning point lies between two
consecutive samples whose alpha_dot goes from < 0 to >= 0 or from > 0 to <= 0; continuous time
(flight.simulate) finds the same zeros of alpha_dot as events.
"""

from __future__ import annotations

import math


def is_turning_point(rate_before: float, rate_after: float) -> bool:
    """alpha_dot changes sign between two consecutive samples."""
    return (rate_before < 0.0 <= rate_after) or (rate_before > 0.0 >= rate_after)


def turning_point_record(time_s: float, theta: float, alpha: float, length: float) -> dict:
    return {"time_s": time_s, "theta_rad": theta, "alpha_deg": math.degrees(alpha),
            "length_m": length}


def turning_point_between(before: tuple, after: tuple) -> dict | None:
    """The turning point between two samples (time, alpha, alpha_rate, theta, length), or None.

    alpha_rate is linear in time near its zero, so the time is interpolated linearly and alpha
    from the earlier sample: alpha = alpha0 + rate0 tau / 2.
    """
    t0, a0, r0, th0, l0 = before
    t1, _a1, r1, th1, l1 = after
    if not is_turning_point(r0, r1):
        return None
    frac = r0 / (r0 - r1)
    tau = frac * (t1 - t0)
    return turning_point_record(t0 + tau, th0 + frac * (th1 - th0), a0 + 0.5 * r0 * tau,
                                l0 + frac * (l1 - l0))


def librations_complete(turning_points: int, librations: int) -> bool:
    """True once `turning_points` make at least `librations` complete librations (> 0)."""
    return librations > 0 and turning_points >= 2 * librations
