"""What the controller and the release logic see: the plant's truth, raw readings, or the filter.

state_source (MissionConfig): "truth" reads the plant's own alpha and alpha_dot (as before);
"measured" feeds today's logic the raw readings (alpha is the latest exit angle, or the GNSS
angle with no angle sensor; alpha_dot the difference of the last two over their stamps);
"estimate" runs core.estimation.LibrationEKF on the readings, and is seen once the filter has
converged (amplitude sigma under 1 deg; before that its amplitude can be anything), and not
while it is diverged: after a divergence the filter re-initialises itself (its recovery rule,
core.estimation) and is seen again once that new start has converged in the same way. The
amplitude is always core.averaging.amplitude_estimate_rad of what is seen, at the mother's
radius (its own orbit).
"""

from __future__ import annotations

import math

from .averaging import amplitude_estimate_rad
from .estimation import Estimate, EstimatorSettings, LibrationEKF
from .sensors import ChannelSpec, SensorSuite, plant_truth, specs_from_config

READY_AMPLITUDE_SIGMA_RAD = 0.0175  # 1 deg: the filter's amplitude is used from here on
EVIDENCE_SIGMAS = 6.0  # the release logic's evidence gate allows this many sigmas of jitter


def evidence_tolerances(cfg) -> tuple[float, float]:
    """(alpha [rad], alpha_rate [rad/s]) jitter the evidence gates (mission.evidence) allow on
    what is seen with cfg.state_source: EVIDENCE_SIGMAS of the angle sensor's reading, and of
    a difference of two over a control period; none on the truth."""
    if cfg.state_source == "truth":
        return 0.0, 0.0
    # the exit angle's noise and quantum only (the controller and the release logic declare
    # just those of the sensor keys)
    sigma = ChannelSpec(noise=cfg.sensor_exit_angle_noise_rad,
                        quantum=cfg.sensor_exit_angle_quantum_rad).sigma
    return EVIDENCE_SIGMAS * sigma, EVIDENCE_SIGMAS * 2.0 * sigma * cfg.control_rate_hz


class Observer:
    """observe(plant) once per control step -> (alpha, alpha_rate, amplitude) or None (nothing
    trustworthy to go on: not converged yet, or diverged and re-initialising); diverged says
    the filter gave up its state (the controller holds, the release disarms)."""

    def __init__(self, cfg):
        self.cfg = cfg
        self.source = cfg.state_source
        specs = self.ekf_specs = specs_from_config(cfg)
        self.suite = SensorSuite(specs, cfg.sensor_seed)
        self.ekf = LibrationEKF(cfg.orbit, EstimatorSettings.from_config(cfg, specs))
        self.angle_sigma = specs["exit_angle"].sigma
        self.raw: list[tuple[float, float]] = []  # the last two (stamp, angle) readings
        self.last: Estimate | None = None
        self.tension_n: float | None = None  # the load cell's last finite reading
        self.dt = 1.0 / cfg.control_rate_hz
        self._ready = False
        self._epoch = 0  # the filter's start that _ready is about

    @property
    def ready(self) -> bool:
        """The filter's current start (the first, or the last re-initialisation after a
        divergence) has converged (its amplitude sigma under 1 deg): until then the controller
        holds and the release logic sees nothing."""
        if self._epoch != self.ekf.epoch:
            self._epoch, self._ready = self.ekf.epoch, False
        if not self._ready and self.last is not None and not self.ekf.diverged:
            self._ready = self.last.amplitude_sigma_rad <= READY_AMPLITUDE_SIGMA_RAD
        return self._ready

    @property
    def diverged(self) -> bool:
        return self.source == "estimate" and self.ekf.diverged

    def evidence_tolerances(self) -> tuple[float, float]:
        return evidence_tolerances(self.cfg)

    def observe(self, plant) -> tuple[float, float, float] | None:
        """Sample the sensors on the plant's truth and observe what they deliver."""
        readings = self.suite.sample(plant.t, plant_truth(plant))
        return self.observe_readings(plant.t, plant.true_anomaly_rad, plant.orbit_radius_m,
                                     readings)

    def observe_readings(self, t: float, theta: float, orbit_radius_m: float,
                         readings) -> tuple[float, float, float] | None:
        """(alpha, alpha_rate, amplitude) at time t from the readings delivered since the last
        call (the estimator node calls this with the readings off its topics); theta and
        orbit_radius_m: the mother's own (its navigation)."""
        mu = self.cfg.orbit.mu_m3_s2
        for m in readings:
            if m.channel == "tension" and math.isfinite(m.value):
                self.tension_n = m.value
        if self.source == "measured":
            for m in readings:
                if m.channel == "exit_angle" and math.isfinite(m.value):
                    self.raw = (self.raw + [(m.stamp_s, m.value)])[-2:]
            if len(self.raw) < 2:
                return None
            (t0, a0), (t1, a1) = self.raw
            rate = (a1 - a0) / (t1 - t0)
            return a1, rate, amplitude_estimate_rad(a1, rate, orbit_radius_m, mu)
        for m in readings:
            self.ekf.feed(m, t)
        self.ekf.advance(t, theta)
        self.last = self.ekf.estimate(t)
        if self.last is None or self.ekf.diverged or not self.ready:
            return None
        e = self.last
        return (e.alpha_rad, e.alpha_rate_rad_s,
                amplitude_estimate_rad(e.alpha_rad, e.alpha_rate_rad_s, orbit_radius_m, mu))
