"""The libration estimator: an extended Kalman filter on the reduced libration dynamics.

State x = [alpha, alpha_dot, b] (rad, rad/s, rad): the libration angle, its rate and the bias of
the exit-angle sensor. The measured reel length l0 and rate dl0/dt are the input (reduced model:
l = l0), the mother's orbit is known (its own navigation): between readings

    alpha_ddot = -theta_ddot - 2 (l0_dot / l0)(alpha_dot + theta_dot) - 3 n^2 sin(alpha) cos(alpha)

(core.models.libration_acceleration, integrated with RK4), b a random walk. Readings:
  exit angle   z = alpha + b                      (only while the measured tension says taut)
  GNSS fix     z = atan2(-y, -x) = alpha          sigma = sigma_xy / |rho|  (fixes b)

Why extended and not unscented: the only nonlinearity is sin(alpha) cos(alpha) over a step of
0.1..1 s against a libration of ~3,000 s, and both measurements are linear in the state; the
linearization error is orders of magnitude below the noise, so an unscented filter's 2n + 1
propagations per step (7 RK4 integrations) would buy nothing, while the EKF's Jacobian is one
line (d(alpha_ddot)/d(alpha) = -3 n^2 cos 2 alpha, d/d(alpha_dot) = -2 l0_dot / l0).

Process noise: a white acceleration density q (what the full model's stretch, longitudinal
ringing and slack snaps add to alpha_ddot), the input's error through
d(alpha_ddot)/d(l0_dot) = -2 (alpha_dot + theta_dot) / l0 (the encoder rate's noise, and the
reel's rate changing by up to a_max T between readings T apart, taken as uniform), and the bias
walk.

Readings are fused in stamp order up to a horizon `fusion_delay_s` behind the present (the
largest latency of the suite), and the estimate is that state predicted to the present. A
reading is refused and counted, never fed, when it is not finite, saturated, out of order
(stamped before the fused horizon, or before the last reading taken on its channel), a repeat
(stamped at the last reading taken on its channel: one sample is evidence once), stale (older
than stale_s on arrival) or outside the gate (NIS above gate_nis).

A refused reading is never evidence, of anything: it is counted by kind (`rejected`) and that is
all. Divergence is judged on what was accepted: the filter declares itself diverged when its
covariance is not positive definite or when no exit-angle or GNSS reading has been accepted for
`divergence_samples` periods of the fastest of them (`evidence_timeout_s`, in stamp time: a
burst of refused readings, at one stamp or many, spans no time of its own and moves nothing;
time the measured tension says slack does not count, no angle reading is expected then).

Recovery (one rule, here, for the sampled loop and the estimator node alike): a diverged filter
drops its state and re-initialises from the next reading, as it started; it stays diverged
(the estimate untrusted: NaN, the release disarmed) until `divergence_samples` consecutive
readings of each channel that sees alpha (`alpha_channels`: the exit angle and the GNSS, those
enabled) have passed the gate of the re-initialised filter: readings that agree with each other
within their noise (sqrt(gate_nis) of their innovation's sigma), through the dynamics. One that
does not restarts the run from itself (counted in `restarts`: a disagreeing reading can delay
the trust, never grant it). Then `epoch` counts one more start, and
core.observer trusts the estimate again once it has converged, as at the start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .averaging import NU2, amplitude_estimate_rad, amplitude_x
from .models import libration_acceleration
from .orbit import KeplerOrbit
from .sensors import ChannelSpec, Measurement

REJECT_KINDS = ("not_finite", "saturated", "out_of_order", "repeat", "stale", "gate", "slack")
ALPHA_CHANNELS = ("exit_angle", "gnss")  # the readings that see alpha (the rest are inputs)
ALPHA_RATE_PRIOR_RAD_S = 2.0e-3  # ~ the peak libration rate at 75 deg in a low orbit
STEP_MAX_S = 1.0  # the prediction's RK4 step


@dataclass
class EstimatorSettings:
    accel_noise: float = 1e-14  # rad^2 / s^3
    gate_nis: float = 16.0
    divergence_samples: int = 20
    taut_tension_n: float = 0.05
    stale_s: float = 5.0
    fusion_delay_s: float = 0.0
    angle: ChannelSpec = field(default_factory=ChannelSpec)
    gnss: ChannelSpec = field(default_factory=ChannelSpec)
    reel_rate: ChannelSpec = field(default_factory=ChannelSpec)
    length_sigma_m: float = 0.0  # the reel length readings' noise
    length_walk_m_per_sqrt_s: float = 0.0  # their random-walk bias
    input_period_s: float = 1.0  # between reel length readings
    alpha_period_s: float = 1.0  # the fastest enabled alpha channel's period
    alpha_channels: tuple[str, ...] = ("exit_angle",)  # the enabled ones (recovery needs each)

    @property
    def evidence_timeout_s(self) -> float:
        """No accepted alpha reading for this long (taut): diverged."""
        return self.divergence_samples * self.alpha_period_s

    @classmethod
    def from_config(cls, cfg, specs: dict[str, ChannelSpec]) -> EstimatorSettings:
        # the latest reading, plus one encoder period: the length reading that ends the
        # interval being fused must be in hand (reel_at)
        encoder = specs["reel_length"]
        delay = (max((s.latency_s for s in specs.values() if s.dropout < 1.0), default=0.0)
                 + 1.0 / (encoder.rate_hz or cfg.control_rate_hz))
        # a channel is read at most once a control step (core.sensors.SensorSuite.sample)
        alpha = tuple(c for c in ALPHA_CHANNELS if specs[c].dropout < 1.0)
        control = 1.0 / cfg.control_rate_hz
        period = min((max(control, 1.0 / (specs[c].rate_hz or cfg.control_rate_hz))
                      for c in alpha), default=control)
        return cls(cfg.estimator_accel_noise_rad2_s3, cfg.estimator_gate_nis,
                   cfg.estimator_divergence_samples, cfg.estimator_taut_tension_n,
                   cfg.estimator_stale_s, delay, specs["exit_angle"], specs["gnss"],
                   specs["reel_rate"], encoder.sigma, encoder.bias_walk,
                   1.0 / (encoder.rate_hz or cfg.control_rate_hz), period, alpha)


@dataclass(frozen=True)
class Estimate:
    """The estimate at time_s (SI) with its covariance over [alpha, alpha_dot, bias]."""

    time_s: float
    alpha_rad: float
    alpha_rate_rad_s: float
    bias_rad: float
    covariance: np.ndarray
    amplitude_rad: float
    amplitude_sigma_rad: float
    diverged: bool


def propagate(orbit: KeplerOrbit, t: float, x, p, theta: float,
              reel: tuple[float, float, float], t_to: float, q) -> tuple[list, list | None, float]:
    """(x, P, theta) advanced from t to t_to with the reel (length, rate, acceleration) at t
    moving at a constant acceleration.

    The mean by RK4 on (theta, alpha, alpha_dot) in steps of at most STEP_MAX_S, the covariance
    by the transition of the linearized dynamics over each step (second order) plus
    q(h, theta_dot, x, l) -> (Q00, Q01, Q11, Q22). In plain floats (three states: numpy's call
    overhead is many times the arithmetic): x a list of 3 floats, P 3 lists of 3 (or None: the
    mean only); returned so."""
    a0, r0, bias = x
    if p is not None:
        (p00, p01, p02), (p10, p11, p12), (p20, p21, p22) = p
    length, length_rate, accel = reel

    def f(th, a, r, tau):
        acc, theta_dot, _ = libration_acceleration(
            orbit, th, a, r, length + (length_rate + 0.5 * accel * tau) * tau,
            length_rate + accel * tau)
        return theta_dot, r, acc

    while t_to - t > 1e-12:
        h = min(STEP_MAX_S, t_to - t)

        k1 = f(theta, a0, r0, 0.0)
        k2 = f(theta + 0.5 * h * k1[0], a0 + 0.5 * h * k1[1], r0 + 0.5 * h * k1[2], 0.5 * h)
        k3 = f(theta + 0.5 * h * k2[0], a0 + 0.5 * h * k2[1], r0 + 0.5 * h * k2[2], 0.5 * h)
        k4 = f(theta + h * k3[0], a0 + h * k3[1], r0 + h * k3[2], h)
        if p is not None:
            r = orbit.radius_m(theta)
            n2 = orbit.mu_m3_s2 / r**3
            # A = [[0, 1, 0], [c, d, 0], [0, 0, 0]]; Phi = I + A h + A^2 h^2 / 2, and
            # A^2 = [[c, d, 0], [d c, c + d^2, 0], [0, 0, 0]]
            c = -NU2 * n2 * math.cos(2.0 * a0)
            d = -2.0 * length_rate / length
            hh = 0.5 * h * h
            f00, f01 = 1.0 + c * hh, h + d * hh
            f10, f11 = c * h + d * c * hh, 1.0 + d * h + (c + d * d) * hh
            q00, q01, q11, q22 = q(h, k1[0], (a0, r0, bias), length)
            m00, m01, m02 = f00 * p00 + f01 * p10, f00 * p01 + f01 * p11, f00 * p02 + f01 * p12
            m10, m11, m12 = f10 * p00 + f11 * p10, f10 * p01 + f11 * p11, f10 * p02 + f11 * p12
            p00, p01 = m00 * f00 + m01 * f01 + q00, m00 * f10 + m01 * f11 + q01
            p10, p11 = m10 * f00 + m11 * f01 + q01, m10 * f10 + m11 * f11 + q11
            p20, p21 = p20 * f00 + p21 * f01, p20 * f10 + p21 * f11
            p02, p12, p22 = m02, m12, p22 + q22
        theta += h / 6.0 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0])
        a0, r0 = (a0 + h / 6.0 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
                  r0 + h / 6.0 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]))
        length, length_rate = (length + (length_rate + 0.5 * accel * h) * h,
                               length_rate + accel * h)
        t += h
    p_out = None if p is None else [[p00, p01, p02], [p10, p11, p12], [p20, p21, p22]]
    return [a0, r0, bias], p_out, theta


def _sandwich(a: list, p: list) -> list:
    """A P A^T of 3 x 3 rows (plain floats)."""
    ap = [[ai[0] * p[0][j] + ai[1] * p[1][j] + ai[2] * p[2][j] for j in range(3)] for ai in a]
    return [[api[0] * aj[0] + api[1] * aj[1] + api[2] * aj[2] for aj in a] for api in ap]


class LibrationEKF:
    """The filter (see the module docstring). feed() the readings as they arrive, then
    estimate(t, theta) for the present."""

    def __init__(self, orbit: KeplerOrbit, settings: EstimatorSettings):
        self.orbit = orbit
        self.s = settings
        self.x: np.ndarray | None = None
        self.p: np.ndarray | None = None
        self.t = 0.0  # the fused horizon
        self.theta = 0.0  # the mother's true anomaly at self.t
        self.lengths: list[tuple[float, float]] = []  # reel length readings (stamp, l0)
        self.rate_reading: tuple[float, float] | None = None  # the last (stamp, reel rate)
        self.tension: float | None = None
        self.buffer: list[Measurement] = []
        self.rejected = dict.fromkeys(REJECT_KINDS, 0)
        self.accepted = 0
        self.diverged = False
        self.divergences = 0  # times declared diverged
        self.diverged_reason = ""
        self.epoch = 0  # starts after a divergence (recoveries)
        self.restarts = 0  # re-initialisation runs broken by a disagreeing reading
        self.run: dict[str, int] = {}  # while diverged: the run of agreeing readings by channel
        self.taken: dict[str, float] = {}  # each channel's last reading taken (its stamp)
        self.evidence_s: float | None = None  # the last accepted alpha reading (or slack)
        self.started = False  # a fused horizon exists (readings before it are out of order)
        self.nis: list[float] = []  # every fused reading's NIS (for the consistency test)
        self.last_reason = ""

    # -- the readings ----------------------------------------------------------------------
    def feed(self, m: Measurement, now_s: float) -> bool:
        """Take one delivered reading into the buffer, or refuse it (counted). True if taken."""
        values = m.value if isinstance(m.value, tuple) else (m.value,)
        if not all(math.isfinite(v) for v in values) or not math.isfinite(m.stamp_s):
            return self._refuse("not_finite", m)
        if m.saturated:
            return self._refuse("saturated", m)
        if now_s - m.stamp_s > self.s.stale_s or m.stamp_s > now_s + 1e-9:
            return self._refuse("stale", m)
        if m.channel in ("reel_length", "reel_rate"):
            self._take_input(m)  # the input, read ahead of the fused horizon
            return True
        if self.started and m.stamp_s < self.t - 1e-9:
            return self._refuse("out_of_order", m)
        self.buffer.append(m)
        return True

    def _in_sequence(self, m: Measurement) -> bool:
        """m is stamped after the last reading taken on its channel, else refused (counted):
        a repeat (the same stamp) or out of order."""
        last = self.taken.get(m.channel)
        if last is not None and m.stamp_s <= last + 1e-9:
            return self._refuse("repeat" if m.stamp_s >= last - 1e-9 else "out_of_order", m)
        return True

    def _refuse(self, kind: str, m: Measurement) -> bool:
        self.rejected[kind] += 1
        self.last_reason = f"{m.channel} at {m.stamp_s:.3f} s: {kind}"
        return False

    # -- fusion ----------------------------------------------------------------------------
    def _q(self, h: float, theta_dot: float, x, length: float) -> tuple[float, ...]:
        """The process noise over h: (Q00, Q01, Q11, Q22) (Q02 = Q12 = 0)."""
        q = self.s.accel_noise
        # The input is the line through the length readings (reel_at). A reading's noise n_k
        # offsets alpha_dot by k n_k, k = 2 (alpha_dot + theta_dot) / l, until the next reading
        # (it does not accumulate: alpha_dot's error is bounded), so alpha integrates a white
        # rate error: a random walk of density k^2 sigma_l^2 T. The encoder's random-walk bias
        # (tether slip) does accumulate: a white rate error k w on alpha_dot.
        kick = 2.0 * (x[1] + theta_dot) / length
        walk_alpha = kick * kick * self.s.length_sigma_m**2 * self.s.input_period_s * h
        g2 = kick * kick * self.s.length_walk_m_per_sqrt_s**2 * h
        w = self.s.angle.bias_walk
        return q * h**3 / 3.0 + walk_alpha, q * h * h / 2.0, q * h + g2, w * w * h

    def _predict_to(self, t_to: float) -> None:
        if self.x is None or not self.lengths:
            return
        if not t_to > self.t + 1e-12:
            return
        x, p = self.x.tolist(), self.p.tolist()
        while t_to > self.t + 1e-12:
            t_next = self._next_break(self.t, t_to)
            x, p, self.theta = propagate(self.orbit, self.t, x, p, self.theta,
                                         self.reel_at(self.t), t_next, self._q)
            self.t = t_next
        self.x, self.p = np.array(x), np.array(p)

    def advance(self, now_s: float, theta_now: float) -> None:
        """Fuse the buffered readings stamped up to now - fusion_delay_s, in stamp order."""
        horizon = now_s - self.s.fusion_delay_s
        ready = sorted((m for m in self.buffer if m.stamp_s <= horizon + 1e-9),
                       key=lambda m: m.stamp_s)
        self.buffer = [m for m in self.buffer if m.stamp_s > horizon + 1e-9]
        for m in ready:
            if self.started and m.stamp_s < self.t - 1e-9:
                self._refuse("out_of_order", m)
                continue
            if not self._in_sequence(m):
                continue
            self._predict_to(m.stamp_s)
            theta_dot = self.orbit.kinematics(theta_now)[2]
            self._use(m, theta_now - theta_dot * (now_s - m.stamp_s))
        self._predict_to(horizon)
        self._check_covariance()
        self._check_evidence()

    def _use(self, m: Measurement, theta_now: float | None) -> None:
        if m.channel in ("reel_length", "reel_rate"):
            return  # inputs: taken on arrival (feed)
        if m.channel == "tension":
            self.tension = m.value
            self.taken[m.channel] = m.stamp_s
            return
        if m.channel == "exit_angle":
            if self.tension is not None and self.tension < self.s.taut_tension_n:
                self._refuse("slack", m)
                if self.evidence_s is not None:
                    self.evidence_s = max(self.evidence_s, m.stamp_s)  # none expected
                return
            z, h, sigma = m.value, (1.0, 0.0, 1.0), m.sigma
        else:  # gnss
            x, y = m.value
            dist = math.hypot(x, y)
            if dist <= 0.0:
                self._refuse("not_finite", m)
                return
            z, h, sigma = math.atan2(-y, -x), (1.0, 0.0, 0.0), m.sigma / dist
        if self.x is None:
            self._initialize(m, z, sigma, theta_now)
            return
        self._update(m, z, h, sigma)

    def reel_at(self, t: float, t_end: float | None = None) -> tuple[float, float, float]:
        """The reel (length, rate, 0) at t for the piece of time from t on: between two length
        readings the straight line through them (the mean rate over the interval, what the
        reel really did: its error is the readings' own, bounded, where holding a rate reading
        would err by half the rate's change over a period, with one sign for half a
        libration); past the last one, the last rate reading carried on."""
        lengths = self.lengths
        for (s0, l0), (s1, l1) in zip(lengths, lengths[1:], strict=False):
            if s0 - 1e-9 <= t < s1 - 1e-9:
                rate = (l1 - l0) / (s1 - s0)
                return l0 + rate * (t - s0), rate, 0.0
        if not lengths:
            return 0.0, 0.0, 0.0
        s_last, l_last = lengths[-1]
        rate = self.rate_reading[1] if self.rate_reading else 0.0
        return l_last + rate * (t - s_last), rate, 0.0

    def _next_break(self, t: float, t_to: float) -> float:
        """The first length reading's stamp in (t, t_to), else t_to (a new piece of input)."""
        for stamp, _l in self.lengths:
            if t + 1e-9 < stamp < t_to - 1e-9:
                return stamp
        return t_to

    def _take_input(self, m: Measurement) -> None:
        if not self._in_sequence(m):
            return
        self.taken[m.channel] = m.stamp_s
        if m.channel == "reel_rate":
            self.rate_reading = (m.stamp_s, m.value)
            return
        self.lengths.append((m.stamp_s, m.value))
        while len(self.lengths) > 2 and self.lengths[1][0] <= self.t - 1e-9:
            self.lengths.pop(0)  # before the fused horizon: no longer needed

    def _initialize(self, m: Measurement, z: float, sigma: float, theta_now: float) -> None:
        bias_sigma = self.s.angle.bias_walk * 1.0 + 1e-9
        self.x = np.array([z, 0.0, 0.0])
        self.p = np.diag([max(sigma, 1e-9) ** 2, ALPHA_RATE_PRIOR_RAD_S**2, bias_sigma**2])
        self.t = m.stamp_s
        self.theta = theta_now
        self.started = True
        self.taken[m.channel] = m.stamp_s
        self.evidence_s = m.stamp_s
        if self.diverged:  # a new start: the run begins with this reading
            self.run = dict.fromkeys(self.s.alpha_channels, 0)
            self.run[m.channel] = 1
            self._recovered_if_run_done()

    def _update(self, m: Measurement, z: float, h: tuple[float, float, float],
                sigma: float) -> None:
        x, p = self.x.tolist(), self.p.tolist()
        innovation = z - (h[0] * x[0] + h[1] * x[1] + h[2] * x[2])
        ph = [row[0] * h[0] + row[1] * h[1] + row[2] * h[2] for row in p]
        s = (h[0] * ph[0] + h[1] * ph[1] + h[2] * ph[2]) + max(sigma, 1e-12) ** 2
        nis = innovation * innovation / s
        if nis > self.s.gate_nis:
            if self.diverged:  # re-initialising: it breaks the run; a new start from it
                self.restarts += 1
                self.last_reason = f"{m.channel} at {m.stamp_s:.3f} s: restarts the run"
                self._initialize(m, z, sigma, self.theta)
                return
            self._refuse("gate", m)  # counted, and nothing else: not evidence
            return
        k = [v / s for v in ph]
        self.x = np.array([xi + ki * innovation for xi, ki in zip(x, k, strict=True)])
        # Joseph form: stays symmetric and positive
        ikh = [[(1.0 if i == j else 0.0) - k[i] * h[j] for j in range(3)] for i in range(3)]
        r = max(sigma, 1e-12) ** 2
        self.p = np.array([[v + k[i] * k[j] * r for j, v in enumerate(row)]
                           for i, row in enumerate(_sandwich(ikh, p))])
        self.accepted += 1
        self.nis.append(nis)
        self.taken[m.channel] = m.stamp_s
        self.evidence_s = max(self.evidence_s or m.stamp_s, m.stamp_s)
        if self.diverged:
            self.run[m.channel] = self.run.get(m.channel, 0) + 1
            self._recovered_if_run_done()

    # -- divergence and recovery -----------------------------------------------------------
    def _diverge(self, reason: str) -> None:
        """Untrusted from here: the state is dropped, the next alpha reading starts anew."""
        self.diverged = True
        self.divergences += 1
        self.diverged_reason = self.last_reason = reason
        self.x = self.p = None
        self.run = dict.fromkeys(self.s.alpha_channels, 0)

    def _recovered_if_run_done(self) -> None:
        if all(n >= self.s.divergence_samples for n in self.run.values()):
            self.diverged = False
            self.epoch += 1
            self.run = {}
            self.last_reason = (f"re-initialised: {self.s.divergence_samples} consecutive "
                                f"agreeing readings of {', '.join(self.s.alpha_channels)}")

    def _check_covariance(self) -> None:
        if self.p is None:
            return
        p = self.p.tolist()
        if not all(math.isfinite(v) for row in p for v in row):
            self._diverge(f"covariance not finite at {self.t:.3f} s")
            return
        # Cholesky of the (alpha, alpha_dot) block, as LAPACK's potrf decides it
        p00, p10, p11 = p[0][0], p[1][0], p[1][1]
        if not (p00 > 0.0 and p11 - (p10 / math.sqrt(p00)) ** 2 > 0.0):
            self._diverge(f"covariance not positive definite at {self.t:.3f} s")

    def _check_evidence(self) -> None:
        """Diverged when no alpha reading was accepted for evidence_timeout_s of stamp time."""
        if self.diverged or self.x is None or self.evidence_s is None:
            return
        if self.t - self.evidence_s >= self.s.evidence_timeout_s - 1e-9:
            self._diverge(f"no alpha reading accepted for {self.t - self.evidence_s:.3f} s "
                          f"(from {self.evidence_s:.3f} s)")

    # -- the present -----------------------------------------------------------------------
    def estimate(self, now_s: float) -> Estimate | None:
        """The state predicted from the fused horizon to now (None before the first reading)."""
        if self.x is None:
            return None
        x, p, theta = self.x.tolist(), self.p.tolist(), self.theta
        t = self.t
        while now_s > t + 1e-12 and self.lengths:
            t_next = self._next_break(t, now_s)
            x, p, theta = propagate(self.orbit, t, x, p, theta, self.reel_at(t), t_next,
                                    self._q)
            t = t_next
        r = self.orbit.radius_m(theta)
        mu = self.orbit.mu_m3_s2
        amp = amplitude_estimate_rad(x[0], x[1], r, mu)
        xx = amplitude_x(x[0], x[1], r, mu)
        if 0.0 < xx < 1.0:
            # x = sin^2 alpha + c alpha_dot^2: first order in the state, plus the second-order
            # variance of the square (var(r^2) = 4 r^2 P11 + 2 P11^2), which is all there is
            # at alpha_dot = 0
            c = r**3 / (NU2 * mu)
            dx = (math.sin(2.0 * x[0]), 2.0 * c * x[1], 0.0)
            var_x = sum((dx[0] * p[0][j] + dx[1] * p[1][j] + dx[2] * p[2][j]) * dx[j]
                        for j in range(3)) + 2.0 * (c * p[1][1]) ** 2
            amp_sigma = math.sqrt(max(0.0, var_x)) / (2.0 * math.sqrt(xx * (1.0 - xx)))
        else:
            amp_sigma = math.inf
        return Estimate(now_s, x[0], x[1], x[2], np.array(p), amp, amp_sigma,
                        self.diverged)
