"""Mission configuration: one flat set of named, unit-suffixed parameters.

Config files are ROS 2 parameter files (`/**: ros__parameters: {...}`), so the same file feeds
`tether-deployer simulate --config` and `ros2 run ... --ros-args --params-file`; a plain flat
mapping is accepted too. MissionConfig's fields and defaults are the mission rows of the one
parameter table (tether_deployer/parameters.yaml, core.schema). Every value is checked here: each
key alone by its row (type, finite, range), then the rules between keys; a bad one raises
ValueError naming its key.
Angles are in degrees only where the key says so (people write these files); everything the
config hands to the physics is converted to SI.

A file may also hold the nodes' own keys (time_mode, ros2_control_controller_name, ...): under
`/**` (every node that declares the key takes it) or in a node's section (`controller:` or
`/controller:`, with its `ros__parameters`), as ROS 2 reads them. Which keys the nodes declare
is the table's (core.schema.node_level_keys), given as an argument. Mission keys belong
under `/**` (or a flat file): the command line and every node must agree on them. Files are
read with a YAML loader that refuses anchors and aliases and nesting deeper than MAX_DEPTH
(parameter files are flat maps; an alias bomb of a few hundred bytes expands to gigabytes), and
files over MAX_FILE_BYTES.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import stat
from dataclasses import fields
from pathlib import Path

from . import schema
from .constants import EARTH_RADIUS_M, MU_EARTH_M3_S2
from .models import Tether
from .orbit import KeplerOrbit
from .schema import DEPLOYMENTS, MODELS  # noqa: F401 - re-exported: the allowed values


class _MissionRules:
    """MissionConfig's methods: the rules between keys and the SI views (its fields and their
    defaults are the table's, tether_deployer/parameters.yaml, through core.schema)."""

    __slots__ = ()

    def __post_init__(self) -> None:
        # Each key alone (type, finite, range): the table's. Then the rules between keys.
        schema.check_all(self.__dict__)
        if self.deployment != "none":
            _check(self.reel_length_min_m <= self.deploy_start_length_m < self.initial_length_m,
                   "deploy_start_length_m", self.deploy_start_length_m,
                   "within [reel_length_min_m, initial_length_m)")
            _check(self.release_after_librations == 0, "release_after_librations",
                   self.release_after_librations, "0 with a deployment (the release logic "
                   "would count the deployment's librations)")
            span = self.initial_length_m - self.deploy_start_length_m
            _check(self.handover_length_m < span, "handover_length_m",
                   self.handover_length_m, "shorter than the deployment")
        if self.deployment == "dynamic":
            _check(self.model == "full", "model", self.model, "'full' with deployment: dynamic "
                   "(the brake acts through the tether's tension)")
            _check(self.tether_damping_n_s > 0.0, "tether_damping_n_s", self.tether_damping_n_s,
                   "> 0 with deployment: dynamic (the brake's payout rate comes from the "
                   "strain rate)")
            _check(self.deploy_start_length_m + self.handover_length_m
                   < self.deploy_stage1_length_m
                   < self.initial_length_m - self.handover_length_m, "deploy_stage1_length_m",
                   self.deploy_stage1_length_m, "between deploy_start_length_m and "
                   "initial_length_m, more than handover_length_m from both")
            _check(self.brake_force_max_n > self.brake_force_min_n, "brake_force_max_n",
                   self.brake_force_max_n, "> brake_force_min_n")
        perigee = self.orbit_radius_m * (1.0 - self.eccentricity)
        _check(self.eccentricity == 0.0 or perigee > EARTH_RADIUS_M, "eccentricity",
               self.eccentricity, "small enough for the mother's perigee to clear the Earth")
        _check(self.reel_length_max_m > self.reel_length_min_m, "reel_length_max_m",
               self.reel_length_max_m, "> reel_length_min_m")
        _check(self.reel_length_min_m <= self.initial_length_m <= self.reel_length_max_m,
               "initial_length_m", self.initial_length_m,
               "within [reel_length_min_m, reel_length_max_m]")
        _check(self.initial_length_m < 0.1 * self.orbit_radius_m, "initial_length_m",
               self.initial_length_m, "much shorter than the orbit radius (< 10 percent)")
        period_s = 2.0 * math.pi * math.sqrt(self.orbit_radius_m**3 / MU_EARTH_M3_S2)
        _check(self.control_rate_hz * period_s >= CONTROL_SAMPLES_PER_ORBIT_MIN,
               "control_rate_hz", self.control_rate_hz,
               f">= {CONTROL_SAMPLES_PER_ORBIT_MIN / period_s:.3g} Hz for this orbit (at least "
               f"{CONTROL_SAMPLES_PER_ORBIT_MIN} samples per orbit: a libration lasts about "
               "0.6 orbit)")
        if self.model == "full":
            _check_axial_mode(self)
        _check(self.gravity == "linear" or self.model != "reduced", "gravity", self.gravity,
               "linear with model reduced (exact gravity: models full and beads)")
        _check(self.model != "beads" or self.tether_segments == 1
               or self.tether_linear_density_kg_m > 0.0, "tether_linear_density_kg_m",
               self.tether_linear_density_kg_m, "> 0 with model beads and tether_segments > 1 "
               "(its inner nodes would have no mass)")

    # -- SI views for the physics ----------------------------------------------------------
    @property
    def orbit(self) -> KeplerOrbit:
        return KeplerOrbit(self.orbit_radius_m, self.eccentricity)

    @property
    def tether(self) -> Tether:
        return Tether(self.tether_stiffness_n, self.tether_damping_n_s)

    @property
    def initial_amplitude_rad(self) -> float:
        return math.radians(self.initial_amplitude_deg)

    @property
    def target_amplitude_rad(self) -> float:
        return math.radians(self.target_amplitude_deg)

    @property
    def initial_true_anomaly_rad(self) -> float:
        return math.radians(self.initial_true_anomaly_deg)

    def replace(self, **changes):
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


#: The mission: one field per mission key of the table (core.schema.PARAMETERS), in its order,
#: with its default; the paper's case. Frozen; the table's per-key checks and the rules between
#: keys run on construction. The field types are the table's ('float', 'int', 'str').
MissionConfig = dataclasses.make_dataclass(
    "MissionConfig",
    [(p.name, {"choice": "str"}.get(p.kind, p.kind), dataclasses.field(default=p.default))
     for p in schema.PARAMETERS],
    bases=(_MissionRules,), frozen=True,
    namespace={"__module__": __name__, "__doc__": "A mission from ejection of the final phase "
               "to release (the keys, units and defaults: tether_deployer/parameters.yaml)."})


def _check(ok: bool, key: str, value, rule: str) -> None:
    if not ok:
        raise ValueError(f"{key}: must be {rule}, got {value}")


# -- the full model's tether: physical limits of its axial mode ------------------------------
# In the full model the tether is a spring EA / l with a dashpot C / l on the capsule's mass m;
# on the vertical it carries the tidal tension 3 n^2 m l, its static strain is 3 n^2 m l / EA,
# its axial mode has omega^2 = EA / (m l) (omega / n = sqrt(3 / strain)) and the damping ratio
# C / (2 sqrt(EA m l)). Three limits keep the model physical and its integrators finite and
# prompt (simulate's LSODA, the plant's fixed-step RK4); each value alone is within its range.
STRAIN_MAX = 0.1  # linear elasticity ends well before: tether fibres break at 3-4 % strain
STRAIN_MIN = 1e-7  # stiffer: inextensible to the integrators' resolution (1e-9 of the length)
DAMPING_RATIO_MAX = 2.0  # fibre tethers ring (ratio << 1); the plant's RK4 is stable to ~2.8
CONTROL_SAMPLES_PER_ORBIT_MIN = 100  # the sampled swing law must resolve the libration


def _check_axial_mode(cfg: MissionConfig) -> None:
    """The three limits above (model 'full'), each refused naming the key that sets it.

    The strain's ceiling is taken where the tension is largest (the longest working length,
    initial_length_m, and the perigee's tidal gradient), its floor and the damping ratio where
    the mode is fastest (the length the mission starts at: deploy_start_length_m with a
    deployment, and the mean motion, by which the orbits' time is counted)."""
    ea, c, m = cfg.tether_stiffness_n, cfg.tether_damping_n_s, cfg.capsule_mass_kg
    a, e = cfg.orbit_radius_m, cfg.eccentricity
    n2_mean = MU_EARTH_M3_S2 / a**3
    n2_perigee = MU_EARTH_M3_S2 / (a * (1.0 - e)) ** 3
    start = cfg.deploy_start_length_m if cfg.deployment != "none" else cfg.initial_length_m
    strain_max = 3.0 * n2_perigee * m * cfg.initial_length_m / ea
    if strain_max > STRAIN_MAX:
        raise ValueError(
            f"tether_stiffness_n: too soft for capsule_mass_kg {m:g} on "
            f"initial_length_m {cfg.initial_length_m:g}: the tidal tension stretches the tether "
            f"by {strain_max:.3g} (3 n^2 m l / EA at perigee), more than {STRAIN_MAX:g} "
            f"(the model is linearly elastic; tether fibres break at 3-4 %), got {ea:g}")
    strain_min = 3.0 * n2_mean * m * start / ea
    if strain_min < STRAIN_MIN:
        raise ValueError(
            f"tether_stiffness_n: too stiff for the full model with capsule_mass_kg {m:g} at "
            f"length {start:g} m: the tidal strain 3 n^2 m l / EA is {strain_min:.3g}, below "
            f"{STRAIN_MIN:g} (inextensible to the integrators' resolution; its axial mode "
            f"{math.sqrt(3.0 / strain_min):.3g} times faster than the orbit): use model "
            f"reduced, or a softer tether or heavier capsule, got {ea:g}")
    ratio = c / (2.0 * math.sqrt(ea * m * start))
    if ratio > DAMPING_RATIO_MAX:
        raise ValueError(
            f"tether_damping_n_s: the tether's axial damping ratio C / (2 sqrt(EA m l)) is "
            f"{ratio:.3g} at length {start:g} m with tether_stiffness_n {ea:g} and "
            f"capsule_mass_kg {m:g}, more than {DAMPING_RATIO_MAX:g} (fibre tethers are "
            f"underdamped; the plant's fixed-step integrator is stable to about 2.8), got {c:g}")


KEYS = tuple(f.name for f in fields(MissionConfig))  # == schema.KEYS


def coerce(key: str, value):
    """Convert a raw value (a YAML scalar or a --set string) to the key's type, or raise."""
    return schema.coerce(key, value)


def parse_set(item: str) -> tuple[str, object]:
    """'KEY=VALUE' from the command line."""
    key, sep, raw = item.partition("=")
    if not sep or not key.strip():
        raise ValueError(f"--set {item!r}: expected KEY=VALUE")
    key = key.strip()
    return key, coerce(key, raw.strip())


def from_mapping(values: dict, base: MissionConfig | None = None) -> MissionConfig:
    """A config from a flat mapping of keys to raw values, over base (default: the defaults)."""
    changes = {str(k): coerce(str(k), v) for k, v in values.items()}
    return (base or MissionConfig()).replace(**changes)


def parameters_section(document) -> dict:
    """The flat parameter mapping of a ROS 2 parameter file (every section's ros__parameters,
    merged), or of a flat file. (What the mission keys of config/*.yaml are; load() reads a file
    by its sections.)"""
    if not isinstance(document, dict):
        raise ValueError("expected a mapping of parameters at the top level")
    sections = [v["ros__parameters"] for v in document.values()
                if isinstance(v, dict) and isinstance(v.get("ros__parameters"), dict)]
    if not sections:
        return document
    merged: dict = {}
    for section in sections:
        merged.update(section)
    return merged


# -- parameter files ---------------------------------------------------------------------------
MAX_FILE_BYTES = 1 << 20  # a parameter file is a few kB
MAX_DEPTH = 8  # file, section, ros__parameters, value: 4 levels; nested names take a few more
EVERY_NODE = "/**"


def _loader():
    import yaml

    class ParameterFileLoader(yaml.SafeLoader):
        """yaml's SafeLoader without anchors, aliases (and so merge keys) and deep nesting."""

        depth = 0

        def compose_node(self, parent, index):
            event = self.peek_event()
            if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None):
                raise yaml.composer.ComposerError(
                    None, None, "anchors and aliases are not allowed in a parameter file",
                    event.start_mark)
            self.depth += 1
            try:
                if self.depth > MAX_DEPTH:
                    raise yaml.composer.ComposerError(
                        None, None, f"nested deeper than {MAX_DEPTH} levels", event.start_mark)
                return super().compose_node(parent, index)
            finally:
                self.depth -= 1

    # YAML 1.1 (PyYAML) reads 1.0e3 and 1e3 as text; YAML 1.2 and ROS 2 read them as floats
    ParameterFileLoader.add_implicit_resolver(
        "tag:yaml.org,2002:float", _FLOAT_1_2, list("-+.0123456789"))
    return ParameterFileLoader


#: YAML 1.2's core-schema floats with an exponent (1.0e3, 1e3, -2.5E-4, .5e1), which YAML 1.1
#: lacks (it needs a dot and a signed exponent).
_FLOAT_1_2 = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")


def _read_regular_file(path: Path, what: str) -> bytes:
    """The bytes of a regular file of at most MAX_FILE_BYTES; ValueError naming it otherwise.
    Opened without blocking (a FIFO would wait for a writer) and checked on the open file
    (a device such as /dev/zero never ends), read at most MAX_FILE_BYTES + 1 bytes."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        try:
            st = os.fstat(fd)
            mode = st.st_mode
            if stat.S_ISREG(mode):
                with os.fdopen(os.dup(fd), "rb") as f:
                    data = f.read(MAX_FILE_BYTES + 1)
        finally:
            os.close(fd)
    except OSError as exc:
        raise ValueError(f"{path}: cannot read {what} ({exc.strerror or exc})") from None
    if not stat.S_ISREG(mode):
        kind = ("a folder" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode)
                else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a socket"
                if stat.S_ISSOCK(mode) else "not a file")
        raise ValueError(f"{path}: {kind}, not a regular file (a {what} is a file of at most "
                         f"{MAX_FILE_BYTES:,} bytes)")
    if len(data) > MAX_FILE_BYTES:
        raise ValueError(f"{path}: {max(len(data), st.st_size):,} bytes, more than "
                         f"a {what}'s {MAX_FILE_BYTES:,}")
    return data


def read_document(path: str | Path, what: str = "config"):
    """A parameter file's YAML document; ValueError naming the file if it cannot be read, is
    not a regular file, not UTF-8, too large, not YAML, or uses anchors, aliases or deep
    nesting. Floats as YAML 1.2 reads them (1.0e3 too)."""
    import yaml

    path = Path(path)
    data = _read_regular_file(path, what)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
                         f"{exc.start})") from None
    try:
        return yaml.load(text, Loader=_loader())
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f", line {mark.line + 1} column {mark.column + 1}" if mark else ""
        raise ValueError(f"{path}: not valid YAML ({exc.problem or exc.context}{where})"
                         ) from None
    except (yaml.YAMLError, ValueError, RecursionError) as exc:
        # ValueError: e.g. an integer of more digits than Python converts
        raise ValueError(f"{path}: not valid YAML ({exc.__class__.__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else ''})") from None


def _flatten(values: dict, prefix: str = "") -> dict:
    """ROS 2's nested parameter names ({a: {b: 1}} is a.b), flat."""
    out = {}
    for key, value in values.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def parameter_sections(document) -> dict[str, dict]:
    """{section name: its parameters (flat)} of a ROS 2 parameter file, or {EVERY_NODE: the
    mapping} of a flat file."""
    if not isinstance(document, dict):
        raise ValueError("expected a mapping of parameters at the top level")
    if not any(isinstance(v, dict) and "ros__parameters" in v for v in document.values()):
        return {EVERY_NODE: _flatten(document)}
    sections = {}
    for name, section in document.items():
        if not (isinstance(section, dict) and set(section) == {"ros__parameters"}
                and isinstance(section["ros__parameters"], dict)):
            raise ValueError(f"{name}: not a node section (at the top level a ROS 2 parameter "
                             "file holds NODE: {ros__parameters: {...}} only)")
        sections[str(name)] = _flatten(section["ros__parameters"])
    return sections


def section_node(name: str) -> str | None:
    """The node a section is for ('controller', '/controller', '/ns/controller',
    '/**/controller'), or None for every node ('/**', '*', '/ns/*')."""
    last = name.strip().strip("/").split("/")[-1]
    return None if last in ("**", "*", "") else last


def split_parameters(sections: dict[str, dict], node_keys=None) -> tuple[dict, dict[str, dict]]:
    """(the mission keys' raw values, {node: the node-level keys' raw values it takes}).

    node_keys: {node name: the keys it declares that are not mission keys}, or a function
    returning it, called only if a section or a key needs it (nodes.params.node_parameter_keys;
    None: the file may hold mission keys only). Node sections override `/**`. Raises ValueError
    naming the section or key: an unknown key, a node that does not exist, a mission key in a
    node's section, a node-level key in a section of a node that does not declare it."""
    known_nodes: dict | None = None

    def nodes() -> dict:
        nonlocal known_nodes
        if known_nodes is None:
            known_nodes = dict((node_keys() if callable(node_keys) else node_keys) or {})
        return known_nodes

    mission: dict = {}
    common: dict[str, dict] = {}
    own: dict[str, dict] = {}
    for name, values in sections.items():
        node = section_node(name)
        if node is not None and node not in nodes():
            raise ValueError(f"section {name!r}: no node {node!r} takes parameters from this "
                             f"file (nodes: {', '.join(nodes()) or 'none known'}; {EVERY_NODE} "
                             "for all)")
        for key, value in values.items():
            key = str(key)
            if key in schema.BY_NAME:
                if node is not None:
                    raise ValueError(f"{name}: {key}: a mission key: put it under {EVERY_NODE} "
                                     "(the command line and every node must agree on it)")
                mission[key] = value
                continue
            if node is None:
                takers = [n for n, keys in nodes().items() if key in keys]
                if not takers and not nodes():
                    schema.coerce(key, value)  # "KEY: unknown parameter (known: ...)"
                if not takers:
                    raise ValueError(f"{key}: unknown parameter (neither a mission key, see "
                                     "python -m tether_deployer.core.schema, nor a key of the "
                                     f"nodes {', '.join(nodes())})")
                for n in takers:
                    common.setdefault(n, {})[key] = value
            elif key in nodes()[node]:
                own.setdefault(node, {})[key] = value
            else:
                raise ValueError(f"{name}: {key}: not a parameter of the {node} node (its own: "
                                 f"{', '.join(sorted(nodes()[node]))}; mission keys go under "
                                 f"{EVERY_NODE})")
    per_node = {n: {**common.get(n, {}), **own.get(n, {})} for n in {*common, *own}}
    return mission, per_node


def load_file(path: str | Path, overrides: dict | None = None, node_keys=None
              ) -> tuple[MissionConfig, dict[str, dict]]:
    """A config file's MissionConfig (overrides: more raw values over the file's) and the node
    keys' raw values per node (split_parameters; node_keys as there). Errors name the file and
    the key."""
    path = Path(path)
    document = read_document(path)
    try:
        values, per_node = split_parameters(parameter_sections(document), node_keys)
        values.update(overrides or {})
        return from_mapping(values), per_node
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


def load(path: str | Path, overrides: dict | None = None, node_keys=None) -> MissionConfig:
    """Read a config file; errors name the file and the key. node_keys: see split_parameters
    (None: mission keys only)."""
    return load_file(path, overrides, node_keys)[0]
