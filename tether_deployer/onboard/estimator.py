"""The estimator node's behaviour without ROS: EstimatorCore (nodes.estimator is its ROS side).

For each plant state (what the mother knows of itself: step, time, true anomaly, orbit radius,
its reel, whether the capsule is attached) and the sensor readings received since the previous
one, the libration estimate to publish: alpha, alpha_rate and amplitude from core.observer's
EKF (state_source estimate) or the raw readings (measured); NaN while the filter has not
converged or has diverged (the controller then holds, the release logic disarms); once the
capsule is released the plant's frozen state passes (its confirmation). A resent state (the same
step) is answered with the same estimate again. The filter's recovery rule is core.estimation's
(a diverged filter re-initialises from a run of agreeing readings).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ..core.observer import Observer
from .actions import ERROR, REPORT, WARNING, Log
from .state import PlantState


class Estimate(NamedTuple):
    """The published estimate: the plant state's own fields with these three replaced (and the
    length: the filter's reduced model, l = l0)."""

    alpha_rad: float
    alpha_rate_rad_s: float
    amplitude_estimate_rad: float
    covariance: tuple | None  # the 3 x 3 of (alpha, alpha_rate, angle bias) row-major, then
    # the amplitude's standard deviation [rad]; None before the filter's first estimate


class EstimatorCore:
    def __init__(self, cfg):
        if cfg.state_source == "truth":
            cfg = cfg.replace(state_source="estimate")  # run alone: estimate
        self.cfg = cfg
        self.observer = Observer(cfg)
        self.readings = 0
        self.last_step: int | None = None

    @property
    def ekf_specs(self):
        return self.observer.ekf_specs

    def reset(self) -> None:
        """A fresh filter (the operator's way to start over; a divergence recovers by itself)."""
        self.observer = Observer(self.cfg)
        self.last_step = None

    def is_resend(self, step: int) -> bool:
        """A state resent (the same step): answered with the same estimate again, and the
        readings wait for the next state."""
        return step == self.last_step

    def on_state(self, state: PlantState, readings: list) -> list:
        """A new plant state and the readings since the last one (core.sensors readings at
        the state's time): the logs and the Estimate, in order."""
        self.readings += len(readings)
        observer, out = self.observer, []
        diverged_before = observer.diverged
        seen = observer.observe_readings(state.stamp_ns * 1e-9, state.true_anomaly_rad,
                                         state.orbit_radius_m, readings) \
            if state.capsule_attached else None
        if observer.diverged and not diverged_before:
            out += [Log(ERROR, f"estimator diverged at step {state.step}: "
                               f"{observer.ekf.diverged_reason}; publishing NaN until it has "
                               "re-initialised and converged"), REPORT]
        elif diverged_before and not observer.diverged:
            out += [Log(WARNING, f"estimator re-initialised at step {state.step}: "
                                 f"{observer.ekf.last_reason}; NaN until converged"), REPORT]
        if seen is None or observer.diverged:
            if state.capsule_attached:
                values = (math.nan, math.nan, math.nan)
            else:  # released: the plant's frozen state passes (its confirmation)
                values = (state.alpha_rad, state.alpha_rate_rad_s, state.amplitude_estimate_rad)
        else:
            values = tuple(seen)
        self.last_step = state.step
        e = observer.last
        covariance = None
        if e is not None:
            covariance = (*e.covariance.ravel().tolist(), e.amplitude_sigma_rad)
        out.append(Estimate(*values, covariance))
        return out
