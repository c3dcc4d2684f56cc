"""core.schema: the loader of the one parameter table, tether_deployer/parameters.yaml
(MissionConfig's per-key checks, the nodes' descriptors, the docs' tables). ROS-free; the
descriptors are tested in test_nodes and test_params_table."""

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from tether_deployer.core import config, schema
from tether_deployer.core.config import MissionConfig

ROOT = Path(__file__).resolve().parents[1]
# config/dispersions*.yaml are montecarlo's dispersions files, not parameter files
# (test_montecarlo, test_landing_batch)
CONFIGS = sorted(p for p in (ROOT / "config").glob("*.yaml")
                 if not p.name.startswith("dispersions"))


def test_the_schema_describes_every_mission_key_with_missionconfigs_defaults():
    fields = dataclasses.fields(MissionConfig)
    assert schema.KEYS == config.KEYS == tuple(f.name for f in fields)
    defaults = MissionConfig()
    for p in schema.PARAMETERS:
        value = getattr(defaults, p.name)
        assert p.default == value and type(p.default) is type(value), p.name
        assert {"choice": "str"}.get(p.kind, p.kind) == next(
            f.type for f in fields if f.name == p.name), p.name


def test_the_docs_tables_are_the_generated_ones():
    """docs/interfaces.md holds markdown_table() and node_markdown_table() between their
    markers: regenerate them with `python -m tether_deployer.core.schema --write` when
    tether_deployer/parameters.yaml changes."""
    text = (ROOT / "docs" / "interfaces.md").read_text()
    assert schema.TABLE_BEGIN in text and schema.NODE_TABLE_BEGIN in text
    assert schema.table_in(text) == schema.markdown_table()
    assert schema.table_in(text, schema.NODE_TABLE_BEGIN, schema.NODE_TABLE_END) == (
        schema.node_markdown_table())
    assert schema.with_tables(text) == text
    for p in schema.NODE_PARAMETERS:  # every node key is in the docs, once, with its nodes
        assert text.count(f"| `{p.name}` |") == 1, p.name


def test_the_schema_needs_neither_numpy_nor_rclpy():
    code = ("import sys, tether_deployer.core.schema as s; s.markdown_table(); "
            "print(sorted(m for m in ('numpy', 'scipy', 'rclpy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=ROOT).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_every_config_file_loads_within_the_schema(path):
    cfg = config.load(path)
    values = config.parameters_section(yaml.safe_load(path.read_text()))
    assert set(values) <= set(schema.KEYS)
    for key, value in values.items():
        schema.check(key, config.coerce(key, value))
        assert getattr(cfg, key) == value, key


def test_the_default_mission_is_unchanged():
    assert config.load(ROOT / "config" / "aslanov2015.yaml") == MissionConfig()
    assert MissionConfig().as_dict() == {p.name: p.default for p in schema.PARAMETERS}


def test_each_bound_is_accepted_or_refused_as_the_schema_says():
    for p in schema.PARAMETERS:
        if not p.numeric:
            for choice in p.choices:
                p.check(choice)
            with pytest.raises(ValueError, match=f"^{p.name}: must be one of"):
                p.check("bogus")
            continue
        for bound, inclusive, outward in ((p.low, p.low_inclusive, -1.0),
                                          (p.high, p.high_inclusive, 1.0)):
            bound = int(bound) if p.kind == "int" else bound
            if inclusive:
                p.check(bound)
            else:
                with pytest.raises(ValueError, match=f"^{p.name}: must be in "):
                    p.check(bound)
            beyond = bound + outward * max(1.0, abs(bound)) * 1e-3
            beyond = round(beyond + outward) if p.kind == "int" else beyond
            with pytest.raises(ValueError, match=f"^{p.name}: must be in "):
                p.check(beyond)
        for bad, what in ((float("nan"), "must be finite"), (float("inf"), "must be finite"),
                          (True, "expected a number"), ("1", "expected a number")):
            with pytest.raises(ValueError, match=f"^{p.name}: {what}"):
                p.check(bad)


@pytest.mark.parametrize("key, value, message", [
    ("control_rate_hz", 1e6, "control_rate_hz: must be in (0, 10000] Hz, got 1000000.0"),
    ("control_rate_hz", 0.0, "control_rate_hz: must be in (0, 10000] Hz, got 0.0"),
    ("lambda_m", 2e6, "lambda_m: must be in [0, 1e6] m, got 2000000.0"),
    ("lambda_m", -1.0, "lambda_m: must be in [0, 1e6] m, got -1.0"),
    ("time_limit_orbits", 2e3, "time_limit_orbits: must be in (0, 1000], got 2000.0"),
    ("capsule_mass_kg", 1e-4, "capsule_mass_kg: must be in (0.001, 1e6) kg, got 0.0001"),
    ("orbit_radius_m", 6.0e6, "orbit_radius_m: must be in (6378137, 1e8] m, got 6000000.0"),
    ("orbit_radius_m", 1e9, "orbit_radius_m: must be in (6378137, 1e8] m, got 1000000000.0"),
    ("tether_stiffness_n", 2e10, "tether_stiffness_n: must be in (0, 1e10] N, got 20000000000.0"),
    ("eccentricity", 1.0, "eccentricity: must be in [0, 1), got 1.0"),
    ("release_after_librations", 1.5, "release_after_librations: expected a whole number"),
    ("model", "stiff", "model: must be one of reduced, full, beads, got 'stiff'"),
    ("gravity", "newton", "gravity: must be one of linear, exact, exact_j2, got 'newton'"),
    ("tether_segments", 0, "tether_segments: must be in [1, 200], got 0"),
    ("tether_segments", 2.5, "tether_segments: expected a whole number"),
    ("tether_linear_density_kg_m", -1e-4, "tether_linear_density_kg_m: must be in [0, 0.1] "
                                          "kg/m, got -0.0001"),
    ("initial_out_of_plane_deg", 50.0, "initial_out_of_plane_deg: must be in [-45, 45] deg, "
                                       "got 50.0"),
    ("mother_mass_kg", -1.0, "mother_mass_kg: must be in [0, 1e9] kg, got -1.0"),
])
def test_missionconfig_refuses_what_the_schema_refuses_naming_the_key(key, value, message):
    with pytest.raises(ValueError) as exc:
        MissionConfig(**{key: value})
    assert str(exc.value).startswith(message)


def test_missionconfig_keeps_the_rules_between_keys():
    for changes, key in (({"reel_length_min_m": 70000.0}, "reel_length_max_m"),
                         ({"initial_length_m": 70000.0}, "initial_length_m"),
                         ({"eccentricity": 0.5}, "eccentricity"),
                         ({"deployment": "static", "deploy_start_length_m": 50.0},
                          "deploy_start_length_m"),
                         ({"deployment": "dynamic", "brake_force_max_n": 0.005},
                          "brake_force_max_n")):
        for p in changes:  # each value alone is within its range
            schema.check(p, changes[p])
        with pytest.raises(ValueError, match=f"^{key}: "):
            MissionConfig(**changes)


def test_coerce_gives_the_keys_type():
    assert config.coerce("lambda_m", "600") == 600.0 and isinstance(
        config.coerce("lambda_m", 600), float)
    assert config.coerce("release_after_librations", "3.0") == 3
    with pytest.raises(ValueError, match="^bogus: unknown parameter"):
        config.coerce("bogus", 1)
    with pytest.raises(ValueError, match="^release_after_librations: expected a whole number"):
        config.coerce("release_after_librations", "1.5")
    with pytest.raises(ValueError, match="^lambda_m: expected a number"):
        config.coerce("lambda_m", True)


def test_format_number_is_short_and_exact():
    for value, text in ((10000.0, "10000"), (1e5, "1e5"), (1e6, "1e6"), (1e10, "1e10"),
                        (6378137.0, "6378137"), (0.75, "0.75"), (0.001, "0.001"), (0.0, "0"),
                        (-360.0, "-360"), (2.5e6, "2.5e6")):
        assert schema.format_number(value) == text
        assert float(text) == value


# -- the corners of the ranges: physical limits between keys (core.config._check_axial_mode) --
@pytest.mark.parametrize("changes, key, why", [
    # a tether too stiff for the full model: strain below 1e-7, LSODA ran out of work (or took
    # minutes) at these before
    ({"tether_stiffness_n": 1e10}, "tether_stiffness_n", "too stiff"),
    ({"tether_stiffness_n": 1e8}, "tether_stiffness_n", "too stiff"),
    ({"capsule_mass_kg": 0.0011}, "tether_stiffness_n", "too stiff"),
    ({"tether_stiffness_n": 1e10, "capsule_mass_kg": 0.0011}, "tether_stiffness_n", "too stiff"),
    ({"orbit_radius_m": 1e8}, "tether_stiffness_n", "too stiff"),  # the tide is 2,000x weaker
    # too soft: the tidal tension stretches it beyond linear elasticity (7e23 N before)
    ({"capsule_mass_kg": 999999.0}, "tether_stiffness_n", "too soft"),
    ({"tether_stiffness_n": 1.0}, "tether_stiffness_n", "too soft"),
    ({"tether_stiffness_n": 1e-3}, "tether_stiffness_n", "too soft"),
    # overdamped beyond what a tether is (and what the plant's RK4 integrates)
    ({"tether_damping_n_s": 1e10}, "tether_damping_n_s", "damping ratio"),
    ({"tether_damping_n_s": 1e10, "tether_stiffness_n": 1e6}, "tether_damping_n_s",
     "damping ratio"),
    # a control period longer than the orbit (185 orbits within a 10-orbit limit before)
    ({"control_rate_hz": 1e-6}, "control_rate_hz", "100 samples per orbit"),
    ({"control_rate_hz": 0.01}, "control_rate_hz", "100 samples per orbit"),
])
def test_the_corners_of_the_ranges_are_refused_by_their_physical_limit(changes, key, why):
    for name, value in changes.items():  # each value alone is within its range
        schema.check(name, value)
    with pytest.raises(ValueError, match=f"^{key}: ") as exc:
        MissionConfig(**changes)
    assert why in str(exc.value) and "\n" not in str(exc.value)


def test_the_tethers_limits_are_the_full_models_only_and_hold_at_their_edges():
    # the reduced model has no tether stiffness: the same values are fine there
    MissionConfig(model="reduced", tether_stiffness_n=1e10, capsule_mass_kg=0.0011,
                  tether_damping_n_s=1e10)
    base = MissionConfig()
    tide = 3.0 * base.orbit.mean_motion_rad_s**2 * base.capsule_mass_kg * base.initial_length_m
    MissionConfig(tether_stiffness_n=tide / 1.01e-7)  # just inside the floor
    with pytest.raises(ValueError, match="^tether_stiffness_n: too stiff"):
        MissionConfig(tether_stiffness_n=tide / 0.99e-7)
    soft = {"tether_damping_n_s": 0.0}  # (1e4 N s would overdamp a tether this soft)
    MissionConfig(tether_stiffness_n=tide / 0.099, **soft)  # just inside the ceiling
    with pytest.raises(ValueError, match="^tether_stiffness_n: too soft"):
        MissionConfig(tether_stiffness_n=tide / 0.101, **soft)
    # with a deployment the strain floor and damping ratio are at the starting length
    with pytest.raises(ValueError, match="^tether_stiffness_n: too stiff"):
        MissionConfig(deployment="static", deploy_start_length_m=100.0,
                      tether_stiffness_n=1e5)
    # the shipped configs and the studies' tethers are within all of them
    for ea, c in ((5e3, 1e4), (2e5, 1e4), (19635.0, 1e3), (19635.0, 1e5), (2e6, 1e6)):
        MissionConfig(tether_stiffness_n=ea, tether_damping_n_s=c)


def test_coerce_refuses_an_integer_beyond_any_float_by_name():
    """A YAML integer of 400 digits raised OverflowError (a traceback) from float()."""
    with pytest.raises(ValueError, match="^lambda_m: must be finite"):
        config.coerce("lambda_m", 10**400)
