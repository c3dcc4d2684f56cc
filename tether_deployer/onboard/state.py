"""The plant's state as the onboard classes receive it: a TetherState as plain data."""

from __future__ import annotations

from typing import NamedTuple


class PlantState(NamedTuple):
    """A TetherState's fields (SI units; stamp in ns of simulated time)."""

    step: int
    stamp_ns: int
    alpha_rad: float
    alpha_rate_rad_s: float
    length_m: float
    length_rate_mps: float
    reel_length_m: float
    reel_rate_mps: float
    tension_n: float
    true_anomaly_rad: float
    true_anomaly_rate_rad_s: float
    orbit_radius_m: float
    amplitude_estimate_rad: float
    capsule_attached: bool
    out_of_plane_rad: float = 0.0  # the tether's angle out of the orbit plane (0: planar)
    out_of_plane_rate_rad_s: float = 0.0

    @property
    def time_s(self) -> float:
        return self.stamp_ns * 1e-9


def periods_old(clock_ns: int | None, stamp_ns: int, control_rate_hz: float,
                limit_periods: float) -> float | None:
    """How many control periods a state stamped stamp_ns is behind /clock, if more than
    limit_periods (the stale-state rule of the controller and the release logic, realtime);
    None if it is not (or no /clock is known)."""
    if clock_ns is None:
        return None
    periods = (clock_ns - stamp_ns) * 1e-9 * control_rate_hz
    return periods if periods > limit_periods else None
