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

    @property
    def time_s(self) -> float:
        return self.stamp_ns * 1e-9
