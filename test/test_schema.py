"""core.schema: the one table of the mission parameters (MissionConfig's per-key checks, the
nodes' descriptors, the docs' table). ROS-free; the descriptors are tested in test_nodes."""

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from tether_deployer.core import config, schema
from tether_deployer.core.config import MissionConfig

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = sorted((ROOT / "config").glob("*.yaml"))


def test_the_schema_describes_every_mission_key_with_missionconfigs_defaults():
    fields = dataclasses.fields(MissionConfig)
    assert schema.KEYS == config.KEYS == tuple(f.name for f in fields)
    defaults = MissionConfig()
    for p in schema.PARAMETERS:
        value = getattr(defaults, p.name)
        assert p.default == value and type(p.default) is type(value), p.name
        assert {"choice": "str"}.get(p.kind, p.kind) == next(
            f.type for f in fields if f.name == p.name), p.name


def test_the_docs_table_is_the_generated_one():
    """docs/interfaces.md holds markdown_table() between the markers: regenerate it with
    `python -m tether_deployer.core.schema` when the schema changes."""
    text = (ROOT / "docs" / "interfaces.md").read_text()
    assert schema.TABLE_BEGIN in text and schema.TABLE_END in text
    assert schema.table_in(text) == schema.markdown_table()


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
    ("time_limit_orbits", 2e5, "time_limit_orbits: must be in (0, 1e5], got 200000.0"),
    ("capsule_mass_kg", 1e-4, "capsule_mass_kg: must be in (0.001, 1e6) kg, got 0.0001"),
    ("orbit_radius_m", 6.0e6, "orbit_radius_m: must be in (6378137, 1e9] m, got 6000000.0"),
    ("tether_stiffness_n", 2e10, "tether_stiffness_n: must be in (0, 1e10] N, got 20000000000.0"),
    ("eccentricity", 1.0, "eccentricity: must be in [0, 1), got 1.0"),
    ("release_after_librations", 1.5, "release_after_librations: expected a whole number"),
    ("model", "stiff", "model: must be one of reduced, full, got 'stiff'"),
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
