"""What the mother satellite can measure of its tether: sensor models on the plant's truth.

Each channel samples one true quantity at its own rate and delivers it after a latency, with a
white noise, a random-walk bias, saturation at +-max, quantization and dropouts, all seeded:

    measured = quantize(clip(true + bias + noise))       bias += bias_walk sqrt(dt) N(0, 1)

Channels (SensorSuite), the plant's truth they read:
  reel_length  the reel encoder's deployed (unstretched) length l0 [m]
  reel_rate    the encoder's rate dl0/dt [m/s]
  tension      the deployer's load cell [N]
  exit_angle   the tether's in-plane angle to the local vertical where it leaves the deployer [rad]
  gnss         a relative GNSS fix of the capsule in the orbital frame (x radial, y along) [m]

The exit angle is the capsule's alpha while the tether is straight (taut: the plant's tether is
a straight line between point masses, stretched or not). A slack tether (distance l below the
unstretched l0) bows; as a circular arc of length l0 on the chord l its end tangent leaves the
chord by beta with beta / sin(beta) = l0 / l, i.e. beta ~ sqrt(6 (l0 / l - 1)). The straight-line
plant has no say on which side it bows: the arc is taken lagging the swing (-sign(alpha_dot)),
the side a tether dragged through the frame trails on. A deployer's angle sensor reads that
tangent, not alpha (the estimator gates the angle on the measured tension for this reason).
On the beads tether, which has a shape, the sensor reads the reel segment's own in-plane angle
(core.beads.BeadsDynamics.exit_angle_rad): a taut chain paying out bows a little, so its chord
is shorter than its rest length while taut, and the arc above would read a bow of degrees there.

The exit-angle sensor is taken to have a second, out-of-plane axis: the tether's angle out of
the orbit plane and its rate (TetherState.out_of_plane_rad, out_of_plane_rate_rad_s), which the
taut law's out-of-plane damping reads. That axis has no noise model yet: the plant's values are
passed on as they are (nodes.estimator copies them into its state estimate; flight.plant gives
them to the law with any state_source).

Everything is SI. ChannelSpec.ideal() (the default of every MissionConfig) has no noise, bias,
quantization, saturation, latency or dropout and samples every control step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .schema import SENSOR_CHANNELS as CHANNELS
from .schema import SENSOR_FIELDS as FIELDS
from .schema import sensor_key as key


def exit_angle_rad(alpha: float, alpha_rate: float, distance_m: float,
                   unstretched_m: float) -> float:
    """The tether's angle to the local vertical at the deployer (see the module docstring)."""
    if distance_m >= unstretched_m or distance_m <= 0.0:
        return alpha
    beta = min(math.sqrt(6.0 * (unstretched_m / distance_m - 1.0)), 0.5 * math.pi)
    return alpha - math.copysign(beta, alpha_rate) if alpha_rate != 0.0 else alpha


@dataclass(frozen=True)
class ChannelSpec:
    """One sensor channel (SI, in the channel's unit). rate_hz 0: every control step; max 0:
    no saturation; quantum 0: no quantization."""

    rate_hz: float = 0.0
    noise: float = 0.0  # white noise standard deviation
    bias_walk: float = 0.0  # random-walk bias: standard deviation per sqrt(second)
    quantum: float = 0.0  # resolution
    max: float = 0.0  # saturation: |reading| <= max
    latency_s: float = 0.0  # from the sample time to its delivery
    dropout: float = 0.0  # probability that a sample is lost

    @property
    def ideal(self) -> bool:
        return self == ChannelSpec()

    @property
    def sigma(self) -> float:
        """Standard deviation of one reading about the biased truth (noise and quantization)."""
        return math.sqrt(self.noise**2 + self.quantum**2 / 12.0)


@dataclass(frozen=True)
class Measurement:
    """One reading: stamped at its sample time, delivered at arrival_s."""

    channel: str
    stamp_s: float
    arrival_s: float
    value: float | tuple[float, float]
    sigma: float
    saturated: bool = False


def _quantized(value: float, quantum: float) -> float:
    """value to the nearest multiple of quantum, ties to even, the sign kept (as numpy.rint)."""
    steps = value / quantum
    if not math.isfinite(steps):
        return value
    return math.copysign(float(round(steps)), steps) * quantum


@dataclass
class Channel:
    """A channel's state: its next sample time, its bias, its random stream."""

    name: str
    spec: ChannelSpec
    rng: np.random.Generator
    bias: float | np.ndarray = 0.0
    next_sample_s: float = 0.0
    last_sample_s: float | None = None

    def sample(self, t: float, truth: float | tuple[float, float]) -> Measurement | None:
        """The reading at time t if one is due (and not dropped), else None."""
        spec = self.spec
        if t + 1e-9 < self.next_sample_s:
            return None
        if spec.rate_hz > 0.0:
            period = 1.0 / spec.rate_hz
            self.next_sample_s = max(self.next_sample_s + period, t + 0.5 * period)
        size = 2 if isinstance(truth, tuple) else None
        if spec.bias_walk > 0.0 and self.last_sample_s is not None:
            self.bias = self.bias + spec.bias_walk * math.sqrt(t - self.last_sample_s) * (
                self.rng.standard_normal(size))
        self.last_sample_s = t
        noise = spec.noise * self.rng.standard_normal(size) if spec.noise > 0.0 else 0.0
        lost = spec.dropout > 0.0 and self.rng.random() < spec.dropout
        if lost:
            return None
        # per axis in plain floats (numpy's call overhead is many times the arithmetic)
        values = [float(v) for v in np.add(np.add(truth, self.bias), noise)] if size else [
            float(truth) + float(self.bias) + float(noise)]
        saturated = False
        if spec.max > 0.0:
            saturated = any(abs(v) >= spec.max for v in values)
            values = [min(max(v, -spec.max), spec.max) for v in values]
        if spec.quantum > 0.0:
            values = [_quantized(v, spec.quantum) for v in values]
        out = (values[0], values[1]) if size else values[0]
        return Measurement(self.name, t, t + spec.latency_s, out, spec.sigma, saturated)


@dataclass
class SensorSuite:
    """The channels of one spacecraft; sample(t, plant) -> the readings delivered by time t."""

    specs: dict[str, ChannelSpec]
    seed: int = 0
    channels: dict[str, Channel] = field(init=False)
    pending: list[Measurement] = field(init=False, default_factory=list)

    def __post_init__(self) -> None:
        streams = np.random.SeedSequence(self.seed).spawn(len(CHANNELS))
        self.channels = {name: Channel(name, self.specs.get(name, ChannelSpec()),
                                       np.random.default_rng(stream))
                         for name, stream in zip(CHANNELS, streams, strict=True)
                         if name in self.specs}

    @classmethod
    def from_config(cls, cfg) -> SensorSuite:
        return cls(specs_from_config(cfg), cfg.sensor_seed)

    def sample(self, t: float, truth: dict) -> list[Measurement]:
        """Sample every channel due at t on truth (the plant's, plant_truth()) and return the
        readings whose arrival is at or before t, in arrival order."""
        for name, channel in self.channels.items():
            m = channel.sample(t, truth[name])
            if m is not None:
                self.pending.append(m)
        due = [m for m in self.pending if m.arrival_s <= t + 1e-9]
        if due:
            self.pending = [m for m in self.pending if m.arrival_s > t + 1e-9]
            due.sort(key=lambda m: (m.arrival_s, m.stamp_s))
        return due


def plant_truth(plant) -> dict:
    """The true values every channel reads, from a flight.plant.PlantSimulator (attached)."""
    length = plant.length_m
    shaped = getattr(plant.dyn, "exit_angle_rad", None)  # core.beads: the tether's own shape
    return {
        "reel_length": plant.reel_length_m,
        "reel_rate": plant.reel_rate_mps,
        "tension": plant.tension_n,
        "exit_angle": (shaped(plant.y) if shaped is not None else
                       exit_angle_rad(plant.alpha_rad, plant.alpha_rate_rad_s, length,
                                      plant.reel_length_m)),
        "gnss": (-length * math.cos(plant.alpha_rad), -length * math.sin(plant.alpha_rad)),
    }


def specs_from_config(cfg) -> dict[str, ChannelSpec]:
    """Every channel's ChannelSpec from a MissionConfig's sensor_* keys."""
    values = cfg.as_dict() if hasattr(cfg, "as_dict") else dict(cfg)
    return {ch: ChannelSpec(**{f: float(values[key(ch, f)]) for f in FIELDS})
            for ch in CHANNELS}
