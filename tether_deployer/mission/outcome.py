"""The release rule that holds on eccentric orbits: arm on the predicted outcome.

release_rule "amplitude" (mission.swing.hold_reached) arms when the energy estimate of the
amplitude reaches the target. On an eccentric orbit the orbit forces the libration and the
mother's radius and speed at the release vary around the orbit, so the amplitude no longer says
where the capsule will go. release_rule "perigee" arms when a release at the next vertical
crossing, with the reel held from now, is predicted (core.prediction, from the state seen and the
mother's orbit) to bring the capsule's two-body perigee to target_perigee_altitude_m or lower,
from a release point above the entry interface.
The reel still holds at target_amplitude_deg (so that pumping stops short of going over the
top); a hold without the perigee reached waits, and the release arms at the first crossing
that gives it.

The prediction is a propagation (about a millisecond), so the sampled loops evaluate it every
perigee_prediction_period_s and keep the verdict in between; flight.simulate evaluates it as an
event on its own steps (mission.rules.ARM_PERIGEE).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..core.constants import EARTH_RADIUS_M, ENTRY_INTERFACE_ALTITUDE_M
from ..core.prediction import predicted_release
from .swing import hold_reached


def perigee_reached(perigee_altitude_m: float, target_perigee_altitude_m: float) -> bool:
    """The perigee rule's condition: the predicted perigee is at the target or lower."""
    return perigee_altitude_m <= target_perigee_altitude_m


def predicted_perigee_altitude_m(orbit, theta, alpha, alpha_rate, length) -> float:
    """The perigee altitude of a release at the next crossing; +inf when there is no crossing
    ahead, or when the capsule would be cut loose below the entry interface (inside the
    atmosphere already: no entry to speak of, core.entry)."""
    outcome = predicted_release(orbit, theta, alpha, alpha_rate, length)
    if outcome is None:
        return math.inf
    if math.hypot(*outcome.position_m[:2]) <= EARTH_RADIUS_M + ENTRY_INTERFACE_ALTITUDE_M:
        return math.inf
    return outcome.perigee_altitude_m


@dataclass
class PerigeeRule:
    """The perigee rule on samples: the prediction every period_s, the verdict in between."""

    orbit: object
    target_perigee_altitude_m: float
    target_amplitude_rad: float
    period_s: float = 10.0
    last_time_s: float | None = None
    predicted_m: float = math.inf
    armed: bool = False

    @classmethod
    def from_config(cls, cfg) -> PerigeeRule | None:
        if cfg.release_rule != "perigee":
            return None
        return cls(cfg.orbit, cfg.target_perigee_altitude_m, cfg.target_amplitude_rad,
                   cfg.perigee_prediction_period_s)

    def update(self, time_s, theta, alpha, alpha_rate, length) -> bool:
        """True while the release should be armed (the prediction at the target)."""
        if self.last_time_s is None or time_s - self.last_time_s >= self.period_s - 1e-9:
            self.last_time_s = time_s
            self.predicted_m = predicted_perigee_altitude_m(self.orbit, theta, alpha,
                                                            alpha_rate, length)
            self.armed = perigee_reached(self.predicted_m, self.target_perigee_altitude_m)
        return self.armed

    def hold(self, amplitude_rad: float) -> bool:
        """The controller's hold: armed, or at the amplitude cap."""
        return self.armed or hold_reached(amplitude_rad, self.target_amplitude_rad)
