"""The mission parameters' schema: one table of every MissionConfig key (pure Python).

For each key: its type ('float', 'int', 'str' or 'choice' with the allowed values), its SI unit
("1": dimensionless, "": a name), its default, its range with whether each bound is inclusive,
whether the ROS 2 nodes declare it read-only, and a description. Three readers:

  core.config.MissionConfig  the per-key checks (type, finite, range); its cross-field rules
                             (e.g. reel_length_max_m > reel_length_min_m) stay there;
  nodes.params               the ParameterDescriptors (description with unit, range, read_only);
  docs/interfaces.md         the parameter table, markdown_table() (test_schema checks the copy).

The defaults are MissionConfig's (the dataclass); the copy here is for the table, and
test_schema checks that the two agree. `python -m tether_deployer.core.schema` prints the table.
No numpy, no rclpy: importable anywhere.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass

from . import tables
from .constants import EARTH_RADIUS_M

KINDS = ("float", "int", "str", "choice")


@dataclass(frozen=True)
class Param:
    """One mission parameter. Numbers have a finite range low..high (each bound inclusive or
    not); a choice has its allowed values; a str has neither."""

    name: str
    kind: str
    unit: str
    default: object
    description: str
    read_only: bool = True
    low: float | None = None
    high: float | None = None
    low_inclusive: bool = True
    high_inclusive: bool = True
    choices: tuple[str, ...] = ()

    @property
    def numeric(self) -> bool:
        return self.kind in ("float", "int")

    def range_text(self) -> str:
        """'(0, 10000]' for a number, 'reduced, full' for a choice, '' for a str."""
        if self.numeric:
            return (("[" if self.low_inclusive else "(") + format_number(self.low) + ", "
                    + format_number(self.high) + ("]" if self.high_inclusive else ")"))
        return ", ".join(self.choices)

    def rule_text(self) -> str:
        """What check() asks for, as in its messages: 'in (0, 10000] Hz'."""
        if self.kind == "choice":
            return f"one of {', '.join(self.choices)}"
        if self.kind == "str":
            return "a string"
        unit = "" if self.unit in ("", "1") else f" {self.unit}"
        return f"in {self.range_text()}{unit}"

    def long_description(self) -> str:
        """The description with the unit and the range: a ROS 2 ParameterDescriptor's text."""
        if self.numeric:
            return f"{self.description} [{self.unit}]; in {self.range_text()}"
        if self.kind == "choice":
            return f"{self.description}; {self.rule_text()}"
        return self.description

    def check(self, value) -> None:
        """Raise ValueError, its message starting with the key, unless value is valid."""
        if self.kind == "choice":
            if value not in self.choices:
                raise ValueError(f"{self.name}: must be {self.rule_text()}, got {value!r}")
            return
        if self.kind == "str":
            if not isinstance(value, str):
                raise ValueError(f"{self.name}: expected a string, got {value!r}")
            return
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{self.name}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ValueError(f"{self.name}: must be finite, got {value}")
        if self.kind == "int" and value != int(value):
            raise ValueError(f"{self.name}: expected a whole number, got {value}")
        low, high = self.low, self.high
        if not ((low <= value if self.low_inclusive else low < value)
                and (value <= high if self.high_inclusive else value < high)):
            raise ValueError(f"{self.name}: must be {self.rule_text()}, got {value}")

    def coerce(self, raw):
        """The value of raw (a YAML scalar or a --set string) in this key's type, or raise
        ValueError. Only the type: check() tests the value."""
        if not self.numeric:
            return str(raw)
        if isinstance(raw, bool):
            raise ValueError(f"{self.name}: expected a number, got {raw!r}")
        try:
            number = float(raw)
        except (TypeError, ValueError):
            raise ValueError(f"{self.name}: expected a number, got {raw!r}") from None
        except OverflowError:  # an integer beyond any float (a YAML 1000...0 of 400 digits)
            raise ValueError(f"{self.name}: must be finite, got an integer too large for a "
                             "float") from None
        if self.kind == "int":
            if not (math.isfinite(number) and number == int(number)):
                raise ValueError(f"{self.name}: expected a whole number, got {raw!r}")
            return int(number)
        return number


def format_number(value: float) -> str:
    """Short and exact: 10000, 0.75, 6378137, 1e6 (a power of ten times 1-3 digits >= 1e5)."""
    if value != 0 and abs(value) >= 1e5:
        mantissa, exponent = f"{value:.15e}".split("e")
        mantissa = mantissa.rstrip("0").rstrip(".")
        if len(mantissa.lstrip("-").replace(".", "")) <= 3:
            return f"{mantissa}e{int(exponent)}"
    return f"{value:.15g}"


_INTERVAL = re.compile(r"^([\[(])\s*([^,\s]+)\s*,\s*([^,\s]+)\s*([\])])$")


def _number(name, kind, unit, default, interval: str, read_only: bool, description: str):
    match = _INTERVAL.match(interval)
    if match is None:
        raise ValueError(f"{name}: bad interval {interval!r}")
    opening, low, high, closing = match.groups()
    return Param(name, kind, unit, default, description, read_only, float(low), float(high),
                 opening == "[", closing == "]")


def _choice(name, default, choices: tuple[str, ...], description: str):
    return Param(name, "choice", "", default, description, True, choices=choices)


ATMOSPHERES = ("exponential", "us1976")  # core.atmosphere.ATMOSPHERE_MODELS
DESCENT_GRAVITIES = ("point_mass", "j2")  # core.descent, below the entry interface
MODELS = ("reduced", "full", "beads")
GRAVITIES = ("linear", "exact", "exact_j2")  # core.fidelity: linearised, core.inertial
DEPLOYMENTS = ("none", "static", "dynamic")
CONTROL_LAWS = ("swing", "taut_swing")  # mission.swing, mission.taut
_F, _I = "float", "int"
RW = False  # read_only: changeable at run time in the nodes that declare it

#: Every MissionConfig key, in the dataclass's order.
PARAMETERS: tuple[Param, ...] = (
    _choice("model", "full", MODELS,
            "dynamics model: reduced (inextensible tether), full (viscoelastic) or beads "
            "(lumped-mass tether in 3-D, core.beads; exact gravity)"),
    _number("lambda_m", _F, "m", 750.0, "[0, 1e6]", RW,
            "swing-law gain lambda: reel rate = -lambda * alpha_dot"),
    _number("initial_amplitude_deg", _F, "deg", 40.0, "(0, 90)", True,
            "initial libration amplitude: start at alpha = +amplitude, alpha_dot = 0"),
    _number("initial_length_m", _F, "m", 25000.0, "(0, 1e7]", True,
            "initial unstretched tether length l0 (with a deployment: the length it ends at); "
            "within [reel_length_min_m, reel_length_max_m], < 10 % of orbit_radius_m"),
    _number("target_amplitude_deg", _F, "deg", 74.5, "(0, 90)", RW,
            "amplitude at which the reel is held and the release armed"),
    _number("release_after_librations", _I, "1", 0, "[0, 1e5]", RW,
            "also arm the release after this many complete librations; 0 = on the amplitude "
            "only (must be 0 with a deployment)"),
    _number("capsule_mass_kg", _F, "kg", 6.0, "(0.001, 1e6)", True, "capsule mass"),
    # 1e8 m: the libration is driven by the Earth's tidal gradient; the Moon's (3.84e8 m away)
    # is 5e-4 of it at 1e8 m but 6 % at 1e9 m, and the model has no Moon.
    _number("orbit_radius_m", _F, "m", 6645.0e3, f"({EARTH_RADIUS_M!r}, 1e8]", True,
            "semi-major axis of the mother satellite's orbit (above Earth's equatorial radius; "
            "up to 1e8 m, where the Moon's tidal gradient is still 5e-4 of the Earth's)"),
    _number("eccentricity", _F, "1", 0.0, "[0, 1)", True,
            "eccentricity of the mother satellite's orbit (its perigee must clear the Earth)"),
    _number("initial_true_anomaly_deg", _F, "deg", 0.0, "[-360, 360]", True,
            "initial true anomaly of the mother satellite"),
    _number("tether_stiffness_n", _F, "N", 19635.0, "(0, 1e10]", True,
            "tether axial stiffness EA (full model)"),
    _number("tether_damping_n_s", _F, "N s", 1.0e4, "[0, 1e10]", True,
            "tether strain-rate damping coefficient C (full model; > 0 with deployment: "
            "dynamic)"),
    _number("reel_rate_max_mps", _F, "m/s", 3.0, "(0, 1000]", RW,
            "reel rate limit (both directions)"),
    _number("reel_accel_max_mps2", _F, "m/s^2", 0.05, "(0, 1000]", RW,
            "reel acceleration and brake deceleration limit"),
    _number("reel_length_min_m", _F, "m", 100.0, "(0, 1e7]", RW,
            "shortest deployed tether length the reel allows"),
    _number("reel_length_max_m", _F, "m", 60000.0, "(0, 1e7]", RW,
            "longest deployed tether length the reel allows; > reel_length_min_m"),
    _number("control_rate_hz", _F, "Hz", 10.0, "(0, 10000]", True,
            "control rate: plant step and controller period are 1 / control_rate_hz of "
            "simulated time"),
    # 1000: the model has no drag; at the default 267 km a satellite lasts weeks, and 1000
    # orbits are two months there (a mission pumps for a few orbits, a deployment for tens).
    _number("time_limit_orbits", _F, "1", 10.0, "(0, 1000]", True,
            "give up after this many orbits without release (the model has no drag: 1000 "
            "orbits are two months in a low orbit)"),
    _choice("deployment", "none", DEPLOYMENTS,
            "deployment before the final phase: none, static, or dynamic (YES2-like: the "
            "static law to stage 1, then payout against the brake)"),
    _number("deploy_start_length_m", _F, "m", 500.0, "(0, 1e7]", True,
            "deployment: start length on the local vertical; within [reel_length_min_m, "
            "initial_length_m)"),
    _number("deploy_rate_gain", _F, "1", 0.3, "(0, 0.75]", True,
            "static deployment: dl0/dt = gain * omega * l0 (sin 2 alpha_e = -4/3 gain)"),
    _number("deploy_approach_gain", _F, "1", 0.5, "(0, 1000]", True,
            "static deployment: dl0/dt = gain * omega * (L - l0) near the end"),
    _number("handover_length_m", _F, "m", 50.0, "(0, 1e7]", True,
            "hand over to the swing law this close to L = initial_length_m; shorter than the "
            "deployment"),
    _number("handover_s", _F, "s", 600.0, "[0, 1e6]", True, "blend window of the hand-over"),
    _number("deploy_stage1_length_m", _F, "m", 3400.0, "(0, 1e7]", True,
            "dynamic deployment: length of the first (static) stage; more than "
            "handover_length_m above deploy_start_length_m and below initial_length_m"),
    _number("deploy_speed_max_mps", _F, "m/s", 8.0, "(0, 1000]", True,
            "dynamic deployment: cruise speed of the brake stage's speed reference"),
    _number("deploy_accel_mps2", _F, "m/s^2", 0.005, "(0, 100]", True,
            "dynamic deployment: speed-up and slow-down of the brake stage's speed reference"),
    _number("deploy_brake_gain_per_s", _F, "1/s", 0.05, "(0, 100]", True,
            "dynamic deployment: speed feedback gain k of the brake"),
    _number("brake_force_min_n", _F, "N", 0.01, "[0, 1e4]", True,
            "least friction force of the reel's brake (it cannot push)"),
    _number("brake_force_max_n", _F, "N", 5.0, "(0, 1e4]", True,
            "greatest friction force of the reel's brake; > brake_force_min_n"),
    # The entry to the ground (core.descent). Fotino: a 40 cm sphere of 6 kg (docs/delivery.md)
    _number("capsule_drag_coefficient", _F, "1", 0.92, "(0, 10]", True,
            "capsule drag coefficient Cd on the reference area (a sphere in hypersonic "
            "continuum flow: 0.92)"),
    _number("capsule_reference_area_m2", _F, "m^2", 0.12566370614359174, "(0, 1000]", True,
            "capsule reference (frontal) area A; ballistic coefficient = mass / (Cd A)"),
    _number("capsule_nose_radius_m", _F, "m", 0.2, "(0, 100]", True,
            "capsule nose radius for the Sutton-Graves heat flux"),
    _choice("atmosphere_model", "us1976", ATMOSPHERES,
            "air density: us1976 (US Standard Atmosphere 1976 to 81 km, ambiance) or "
            "exponential (Vallado's piecewise fit, 0..1000 km)"),
    _number("atmosphere_density_scale", _F, "1", 1.0, "(0, 10]", True,
            "factor on the atmosphere's density (solar activity, model error)"),
    _choice("descent_gravity", "j2", DESCENT_GRAVITIES,
            "gravity below the entry interface: point_mass or j2 (the coast to the interface "
            "is Keplerian)"),
    _number("orbit_inclination_deg", _F, "deg", 62.9, "[0, 180]", True,
            "inclination of the mother satellite's orbit (Foton-M3: 62.9)"),
    _number("orbit_raan_deg", _F, "deg", 0.0, "[-360, 360]", True,
            "longitude of the mother's ascending node at the mission's start (t = 0): its "
            "right ascension measured from the Greenwich meridian then"),
    _number("initial_argument_of_latitude_deg", _F, "deg", 0.0, "[-360, 360]", True,
            "the mother's argument of latitude at the start (perigee argument + true anomaly)"),
)

# -- sensors, the estimator and the release rule (core.sensors, core.estimation, mission.outcome)
RELEASE_RULES = ("amplitude", "perigee")
STATE_SOURCES = ("truth", "measured", "estimate")
SENSOR_CHANNELS = ("reel_length", "reel_rate", "tension", "exit_angle", "gnss")
SENSOR_FIELDS = ("rate_hz", "noise", "bias_walk", "quantum", "max", "latency_s", "dropout")
_SENSOR_UNITS = {"reel_length": ("m", "m"), "reel_rate": ("mps", "m/s"),
                 "tension": ("n", "N"), "exit_angle": ("rad", "rad"), "gnss": ("m", "m")}
_SENSOR_WHAT = {"reel_length": "reel encoder, deployed length", "reel_rate": "reel encoder, "
                "rate", "tension": "deployer load cell", "exit_angle": "tether exit-angle "
                "sensor", "gnss": "relative GNSS fix of the capsule (per axis)"}


def sensor_key(channel: str, field_name: str) -> str:
    """The key of one sensor channel's field: sensor_exit_angle_noise_rad, ..."""
    unit = _SENSOR_UNITS[channel][0]
    suffix = {"rate_hz": "rate_hz", "latency_s": "latency_s", "dropout": "dropout",
              "bias_walk": f"bias_walk_{unit}_per_sqrt_s"}.get(field_name, f"{field_name}_{unit}")
    return f"sensor_{channel}_{suffix}"


def _sensor_params() -> tuple[Param, ...]:
    out = []
    for ch in SENSOR_CHANNELS:
        unit, what = _SENSOR_UNITS[ch][1], _SENSOR_WHAT[ch]
        rows = {"rate_hz": ("Hz", "[0, 1e4]", "sample rate (0: every control step)"),
                "noise": (unit, "[0, 1e6]", "white noise, standard deviation"),
                "bias_walk": (f"{unit}/s^0.5", "[0, 1e6]", "random-walk bias, standard "
                              "deviation per square root of a second"),
                "quantum": (unit, "[0, 1e6]", "resolution (0: none)"),
                "max": (unit, "[0, 1e9]", "saturation, largest magnitude (0: none)"),
                "latency_s": ("s", "[0, 100]", "delay from the sample to its delivery"),
                "dropout": ("1", "[0, 1]", "probability that a sample is lost (1: the "
                            "channel is off)")}
        for f in SENSOR_FIELDS:
            u, interval, text = rows[f]
            default = 1.0 if (ch == "gnss" and f == "dropout") else 0.0
            out.append(_number(sensor_key(ch, f), _F, u, default, interval, True,
                               f"{what}: {text}"))
    return tuple(out)


PARAMETERS += (
    _choice("release_rule", "amplitude", RELEASE_RULES,
            "what arms the release (and holds the reel): amplitude (the estimate at "
            "target_amplitude_deg) or perigee (a release at the next vertical crossing "
            "predicted to bring the capsule's perigee to target_perigee_altitude_m or lower; "
            "the reel also holds at target_amplitude_deg)"),
    _number("target_perigee_altitude_m", _F, "m", 0.0, "[-6.4e6, 1e7]", RW,
            "release_rule perigee: the capsule's two-body perigee altitude to arm at (above "
            "the equatorial radius; the entry interface is 120 km)"),
    _number("perigee_prediction_period_s", _F, "s", 10.0, "(0, 1e5]", True,
            "release_rule perigee: how often the sampled loop predicts the release's perigee"),
    _choice("state_source", "truth", STATE_SOURCES,
            "what the controller and the release logic read: truth (the plant's state), "
            "measured (raw sensor readings: alpha from the exit angle, its rate by "
            "differences) or estimate (the Kalman filter, core.estimation)"),
    _number("sensor_seed", _I, "1", 0, "[0, 2147483647]", True,
            "seed of the sensors' noise, bias walks and dropouts"),
) + _sensor_params() + (
    _number("estimator_accel_noise_rad2_s3", _F, "rad^2/s^3", 1e-14, "[0, 1]", True,
            "estimator: process noise density on the libration's angular acceleration (the "
            "full model's stretch and snaps that the filter's reduced model lacks)"),
    _number("estimator_gate_nis", _F, "1", 16.0, "(0, 1e6]", True,
            "estimator: refuse a reading whose normalized innovation squared exceeds this "
            "(16: chi-square, 1 degree of freedom, p = 6e-5)"),
    _number("estimator_divergence_samples", _I, "1", 20, "[1, 1e6]", True,
            "estimator: this many angle periods with no reading accepted (or a covariance "
            "not positive definite) declare the filter diverged; it re-initialises after this "
            "many consecutive agreeing readings of each angle channel (core.estimation)"),
    _number("estimator_taut_tension_n", _F, "N", 0.05, "[0, 1e4]", True,
            "estimator: exit-angle readings are used only while the measured tension is at "
            "least this (a slack tether bows away from the capsule)"),
    _number("estimator_stale_s", _F, "s", 5.0, "(0, 1e5]", True,
            "estimator: readings older than this on arrival are refused as stale"),
    # the high-fidelity plant (core.inertial, core.beads)
    _choice("gravity", "linear", GRAVITIES,
            "gravity of the full model: linear (the gravity gradient to first order in l/R), "
            "exact (inverse-square field, inertial frame) or exact_j2 (plus Earth's J2, "
            "equatorial orbit); beads is always exact"),
    _number("mother_mass_kg", _F, "kg", 0.0, "[0, 1e9]", True,
            "mother satellite's mass with exact gravity; 0 = infinitely heavy (its orbit "
            "Keplerian, as the linearised model takes it)"),
    _number("tether_segments", _I, "1", 20, "[1, 200]", True,
            "beads: number of tether segments N at initial_length_m (nodes are inserted or "
            "removed at the reel as it pays out or reels in)"),
    _number("tether_linear_density_kg_m", _F, "kg/m", 1.9e-4, "[0, 0.1]", True,
            "beads: tether mass per unit length (0.5 mm Dyneema: 1.96e-7 m^2 x 970 kg/m^3)"),
    _number("beads_wall_budget_s", _F, "s", 600.0, "(0, 1e6]", True,
            "beads: longest wall time simulate may take: a run estimated longer (its RK4 step "
            "follows the tether's fastest mode) is refused before it starts"),
    _number("initial_out_of_plane_deg", _F, "deg", 0.0, "[-45, 45]", True,
            "beads: initial angle of the tether out of the orbit plane"),
    _number("initial_out_of_plane_rate_deg_s", _F, "deg/s", 0.0, "[-0.5, 0.5]", True,
            "beads: initial out-of-plane angular rate of the tether"),
    # the taut-tether law (mission.taut)
    _choice("control_law", "swing", CONTROL_LAWS,
            "reel law of the final phase: swing (the paper's, mission.swing) or taut_swing (the "
            "swing law with a tension guard, out-of-plane damping and a final reel-in, "
            "mission.taut)"),
    _number("tension_min_n", _F, "N", 0.0, "[0, 1e4]", True,
            "least tether tension a mission must keep in every segment (taut_swing's floor)"),
    _number("taut_tension_margin_n", _F, "N", 0.05, "[0, 1e4]", True,
            "taut_swing: the reel stops paying out, or reels in, when the predicted or measured "
            "tension falls to tension_min_n plus this"),
    _number("taut_out_of_plane_gain_mps", _F, "m/s", 1.0, "[0, 1000]", True,
            "taut_swing: reel rate that damps the out-of-plane libration (paid out near its "
            "vertical, reeled in near its turning points; 0: off)"),
    _number("taut_final_reel_in_mps", _F, "m/s", 3.0, "[0, 1000]", True,
            "taut_swing: after the hold latch, reel in at this rate on the swing toward the "
            "vertical until the release (clamped to reel_rate_max_mps; 0: hold)"),
    _number("taut_payout_bias_mps", _F, "m/s", 0.5, "[-1000, 1000]", True,
            "taut_swing: constant reel rate added to the swing law while pumping, so that the "
            "tether grows toward reel_length_max_m"),
)

BY_NAME: dict[str, Param] = {p.name: p for p in PARAMETERS}
KEYS: tuple[str, ...] = tuple(BY_NAME)

for _p in PARAMETERS:  # the table's own consistency, once at import
    assert _p.kind in KINDS, _p.name
    assert "|" not in _p.description, _p.name  # a markdown table cell
    if _p.numeric:
        assert _p.low is not None and _p.high is not None and _p.low < _p.high, _p.name
        assert math.isfinite(_p.low) and math.isfinite(_p.high), _p.name
    _p.check(_p.default)
del _p


def check(key: str, value) -> None:
    """Raise ValueError naming key unless value is valid for it (type, finite, range)."""
    param = BY_NAME.get(key)
    if param is None:
        raise ValueError(f"{key}: unknown parameter (known: {', '.join(KEYS)})")
    param.check(value)


def check_all(values: Mapping) -> None:
    """Check every key of the schema in values (a MissionConfig's fields); the first bad one
    raises ValueError naming it."""
    for param in PARAMETERS:
        param.check(values[param.name])


def coerce(key: str, raw):
    """raw (a YAML scalar or a --set string) in key's type, or raise ValueError naming key."""
    param = BY_NAME.get(key)
    if param is None:
        raise ValueError(f"{key}: unknown parameter (known: {', '.join(KEYS)})")
    return param.coerce(raw)


# -- the docs' table ---------------------------------------------------------------------------
TABLE_BEGIN = ("<!-- mission parameters: generated by tether_deployer.core.schema.markdown_table()"
               " (python -m tether_deployer.core.schema); test_schema checks this copy -->")
TABLE_END = "<!-- end of the mission parameters -->"


def _default_text(param: Param) -> str:
    if param.numeric:
        return format_number(param.default)
    return str(param.default)


def markdown_table() -> str:
    """The mission parameters as a markdown table (docs/interfaces.md)."""
    return tables.markdown_table(
        ["parameter", "type", "unit", "default", "range", "at run time", "description"],
        [[f"`{p.name}`", p.kind, p.unit or "-", _default_text(p), p.range_text() or "-",
          "read-only" if p.read_only else "changeable", p.description] for p in PARAMETERS]
    ).rstrip("\n")


def table_in(text: str) -> str:
    """The table between TABLE_BEGIN and TABLE_END in a document's text ('' if none)."""
    start = text.find(TABLE_BEGIN)
    end = text.find(TABLE_END, start + 1)
    if start < 0 or end < 0:
        return ""
    return text[start + len(TABLE_BEGIN):end].strip("\n")


if __name__ == "__main__":
    print(f"{TABLE_BEGIN}\n\n{markdown_table()}\n\n{TABLE_END}")
