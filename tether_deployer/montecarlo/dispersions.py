"""The dispersions file and the per-sample draw.

    parameters:
      capsule_mass_kg: {distribution: normal, sigma: 0.1, source: "..."}
      initial_amplitude_deg: {distribution: truncated_normal, sigma: 1.0, low: 37, high: 43}
      lambda_m: {distribution: uniform, low: 700.0, high: 800.0}

Every key is a numeric MissionConfig key (core.schema), or one of CUT_KEYS: what no config
holds, a sample's own error at the release (mean 0 by default): release_delay_s (the cut that
long after the trigger), sensor_angle_error_rad and sensor_rate_error_rad_s (the errors of the
libration angle and rate the trigger and the landing rule's prediction see; chunk.run_chunk
applies them). normal and truncated_normal take
`sigma` (> 0) and an optional `mean` (default: the config's value); truncated_normal and uniform
take `low` < `high` within the key's range, and truncated_normal's bounds must hold the mean.
`source` (text) says where a value comes from. Anything else is refused by name, the whole file
before any sample runs.

Draws: sample i takes its own SeedSequence(seed, spawn_key=(i,)) and from it one uniform number
per parameter in the file's order (its generate_state words), turned into the value by the
inverse CDF.
So a sample's inputs depend on (seed, i) alone: not on chunks, workers or the order of work.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr, ndtri

from ..core import schema

DISTRIBUTIONS = {
    "normal": ({"sigma"}, {"mean", "source"}),
    "uniform": ({"low", "high"}, {"source"}),
    "truncated_normal": ({"sigma", "low", "high"}, {"mean", "source"}),
}
class CutKey:
    """A dispersion key no MissionConfig holds (a sample's error at the release): its range,
    checked as a schema parameter's (Param.check's one line)."""

    kind = "float"
    numeric = True

    def __init__(self, name: str, low: float, high: float, description: str):
        self.name, self.low, self.high, self.description = name, low, high, description

    def check(self, value: float) -> None:
        if not self.low <= value <= self.high:
            raise ValueError(f"{self.name}: must be in [{self.low:g}, {self.high:g}], got "
                             f"{value:g}")


#: The release's errors a dispersion may draw (their ranges: a delay up to a tenth of a minute,
#: errors up to some degrees and some percent of the crossing's rate, ~1e-3 rad/s).
CUT_KEYS = {k.name: k for k in (
    CutKey("release_delay_s", 0.0, 10.0, "the cut after the trigger [s]"),
    CutKey("sensor_angle_error_rad", -0.1, 0.1,
           "the libration angle's error the trigger and the prediction see [rad]"),
    CutKey("sensor_rate_error_rad_s", -1e-4, 1e-4,
           "the libration rate's error the prediction sees [rad/s]"))}


def param_of(key: str):
    """The schema parameter of a dispersed key, or its CutKey; None if neither."""
    return CUT_KEYS.get(key) or schema.BY_NAME.get(key)


#: The most samples one run takes (100x the issue's benchmark; Parquet and the summary scale).
MAX_SAMPLES = 10_000_000


@dataclass(frozen=True)
class Dispersion:
    key: str
    distribution: str
    mean: float
    sigma: float = math.nan
    low: float = math.nan
    high: float = math.nan
    source: str = ""

    def as_dict(self) -> dict:
        """The dispersion as summary.json and the Parquet metadata give it."""
        return {"distribution": self.distribution, "mean": self.mean, "sigma": self.sigma,
                "low": self.low, "high": self.high, "source": self.source}

    def value(self, u):
        """The values at cumulative probabilities u in (0, 1) (an array)."""
        u = np.asarray(u, dtype=float)
        if self.distribution == "uniform":
            return self.low + (self.high - self.low) * u
        if self.distribution == "normal":
            return self.mean + self.sigma * ndtri(u)
        pa = ndtr((self.low - self.mean) / self.sigma)
        pb = ndtr((self.high - self.mean) / self.sigma)
        return np.clip(self.mean + self.sigma * ndtri(pa + u * (pb - pa)), self.low, self.high)


def _number(where: str, raw) -> float:
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        raise ValueError(f"{where}: expected a number, got {raw!r}")
    if not math.isfinite(raw):
        raise ValueError(f"{where}: must be finite, got {raw}")
    return float(raw)


def parse(data, base_values: dict, name: str = "dispersions") -> tuple[Dispersion, ...]:
    """The dispersions of a loaded file (data) over a config's values; ValueError naming the
    file, the key and the field of the first thing wrong."""
    if not isinstance(data, dict) or set(data) - {"parameters"}:
        extra = sorted(set(data) - {"parameters"}) if isinstance(data, dict) else []
        raise ValueError(f"{name}: expected a mapping with 'parameters' only"
                         + (f" (unknown: {', '.join(map(str, extra))})" if extra else ""))
    params = data.get("parameters")
    if not isinstance(params, dict) or not params:
        raise ValueError(f"{name}: parameters: expected a mapping of config keys")
    out = []
    for key, spec in params.items():
        where = f"{name}: parameters.{key}"
        param = param_of(key)
        if param is None:
            raise ValueError(f"{where}: unknown parameter (a MissionConfig key: "
                             "tether-deployer's docs/interfaces.md, or one of "
                             f"{', '.join(CUT_KEYS)})")
        if not param.numeric:
            raise ValueError(f"{where}: not a number ({param.kind}); only numeric keys disperse")
        if not isinstance(spec, dict) or "distribution" not in spec:
            raise ValueError(f"{where}: expected a mapping with a distribution")
        dist = spec["distribution"]
        if not isinstance(dist, str) or dist not in DISTRIBUTIONS:
            raise ValueError(f"{where}: distribution: unknown {dist!r} (known: "
                             f"{', '.join(DISTRIBUTIONS)})")
        required, optional = DISTRIBUTIONS[dist]
        for field in spec:
            if not isinstance(field, str):
                raise ValueError(f"{where}: {field!r}: a field name must be text")
        fields = set(spec) - {"distribution"}
        for field in sorted(fields - required - optional):
            raise ValueError(f"{where}: {field}: unknown field for {dist} (takes "
                             f"{', '.join(sorted(required | optional))})")
        for field in sorted(required - fields):
            raise ValueError(f"{where}: {field}: missing for {dist}")
        source = spec.get("source", "")
        if not isinstance(source, str):
            raise ValueError(f"{where}: source: expected text, got {source!r}")
        values = {f: _number(f"{where}: {f}", spec[f]) for f in fields - {"source"}}
        mean = values.get("mean", float(base_values.get(key, 0.0)) if key not in CUT_KEYS
                          else 0.0)
        if "mean" in values:
            try:
                param.check(mean)
            except ValueError as exc:
                raise ValueError(f"{where}: mean: {exc}") from None
        if "sigma" in values and not values["sigma"] > 0.0:
            raise ValueError(f"{where}: sigma: must be > 0, got {values['sigma']}")
        if "low" in values:
            low, high = values["low"], values["high"]
            if not low < high:
                raise ValueError(f"{where}: low: must be < high, got {low} >= {high}")
            for field in ("low", "high"):
                try:
                    param.check(values[field])
                except ValueError as exc:
                    raise ValueError(f"{where}: {field}: {exc}") from None
            if dist == "truncated_normal" and not low <= mean <= high:
                raise ValueError(f"{where}: low, high: the bounds [{low}, {high}] exclude the "
                                 f"mean {mean}")
        out.append(Dispersion(key, dist, mean, values.get("sigma", math.nan),
                              values.get("low", math.nan), values.get("high", math.nan), source))
    return tuple(out)


def load(path, base_values: dict) -> tuple[Dispersion, ...]:
    """parse() of a YAML file, read as the parameter files are (core.config.read_document: no
    anchors or aliases, a regular file of at most 1 MiB, UTF-8, 1.0e3 a float)."""
    from ..core.config import read_document

    return parse(read_document(path, "dispersions file"), base_values, str(path))


def check_samples(samples: int) -> None:
    if not 1 <= samples <= MAX_SAMPLES:
        raise ValueError(f"--samples: must be in [1, {MAX_SAMPLES}] (the stated cap), got "
                         f"{samples}")


def uniforms(seed: int, index: int, count: int) -> np.ndarray:
    """Sample index's `count` uniform numbers in (0, 1): the top 53 bits of the 64-bit words of
    its own SeedSequence(seed, spawn_key=(index,)), centred in their bins. They depend on
    (seed, index) alone."""
    words = np.random.SeedSequence(seed, spawn_key=(index,)).generate_state(count, np.uint64)
    return ((words >> np.uint64(11)).astype(float) + 0.5) / float(1 << 53)


def draw_chunk(dispersions: tuple[Dispersion, ...], seed: int, start: int, stop: int) -> dict:
    """The values of samples start..stop-1, {key: array} (int keys rounded)."""
    u = np.array([uniforms(seed, i, len(dispersions)) for i in range(start, stop)]).reshape(
        stop - start, len(dispersions))
    out = {}
    for k, d in enumerate(dispersions):
        x = d.value(u[:, k])
        out[d.key] = np.rint(x) if param_of(d.key).kind == "int" else x
    return out


def draw(dispersions: tuple[Dispersion, ...], seed: int, index: int) -> dict:
    """Sample index's values, {key: value}: draw_chunk of that sample alone."""
    return {key: v[0].item() if param_of(key).kind == "float" else int(v[0])
            for key, v in draw_chunk(dispersions, seed, index, index + 1).items()}
