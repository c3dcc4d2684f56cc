"""The one parameter table (tether_deployer/parameters.yaml, core.schema): every key, mission
and node alike, is written there once, and MissionConfig, the nodes' descriptors and checks,
--set, the file checks and the docs' tables are generated from it."""

import ast
import importlib
import re
from pathlib import Path

import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter

from tether_deployer.core import config, schema
from tether_deployer.core.config import MissionConfig
from tether_deployer.nodes import params

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "tether_deployer"
ROS_TYPES = {"float": ParameterType.PARAMETER_DOUBLE, "int": ParameterType.PARAMETER_INTEGER,
             "str": ParameterType.PARAMETER_STRING, "choice": ParameterType.PARAMETER_STRING,
             "bool": ParameterType.PARAMETER_BOOL}


# -- one default, one description ----------------------------------------------------------------
def test_missionconfigs_fields_and_defaults_are_the_tables_own():
    fields = config.fields(MissionConfig)
    assert tuple(f.name for f in fields) == schema.KEYS
    for f, p in zip(fields, schema.PARAMETERS, strict=True):
        assert f.default is p.default, p.name  # the table's object, not a copy of it
        assert f.type == {"choice": "str"}.get(p.kind, p.kind), p.name


def test_no_module_writes_a_default_of_the_table_again():
    """core/config.py assigns no field default (MissionConfig is made from the table) and no
    node module has a parameter tuple ('key': (default, description, ...)) any more."""
    tree = ast.parse((PACKAGE / "core" / "config.py").read_text())
    assigned = {t.target.id for c in ast.walk(tree) if isinstance(c, ast.ClassDef)
                for t in c.body if isinstance(t, ast.AnnAssign)}
    assert not assigned & set(schema.KEYS), sorted(assigned & set(schema.KEYS))
    every = set(schema.KEYS) | set(schema.NODE_BY_NAME)
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_text()
        for key in re.findall(r"""["'](\w+)["']\s*:\s*\(""", text):
            assert key not in every, f"{path.relative_to(ROOT)}: {key} described again"


def test_a_key_shared_by_nodes_has_one_row():
    """The plant's and the reel driver's watchdog and joint keys, the ros2_control name of the
    controller, recorder and driver: one description each, a node's own default or read_only
    only where the table says so."""
    for key in ("command_timeout_periods", "lockstep_resends", "reel_joint_type",
                "ros2_control_controller_name", "summary_file"):
        row = schema.NODE_BY_NAME[key]
        assert len(row.nodes) > 1, key
        texts = {schema.node_parameter(n, key).description for n in row.nodes}
        assert texts == {row.description}, key
    assert schema.node_parameter("reel_driver", "ros2_control_controller_name").default == (
        "reel_velocity_controller")
    assert schema.node_parameter("controller", "ros2_control_controller_name").default == ""
    assert schema.node_parameter("reel_driver", "lockstep_resends").read_only
    assert not schema.node_parameter("plant", "lockstep_resends").read_only


def test_the_nodes_take_what_their_rules_read():
    """The table says which nodes take a key; the groups the nodes' code reads are within."""
    from tether_deployer.core.fidelity import FIDELITY_KEYS
    from tether_deployer.mission.evidence import EVIDENCE_KEYS
    from tether_deployer.nodes.sensors import SENSOR_KEYS, STATE_INPUT_KEYS

    deployment = {k for k in schema.KEYS if k.startswith(("deploy", "handover", "brake_force"))}
    need = {"plant": {*FIDELITY_KEYS, *SENSOR_KEYS, *deployment},
            "controller": {*EVIDENCE_KEYS, *STATE_INPUT_KEYS, *deployment, "lambda_m"},
            "release_logic": {*EVIDENCE_KEYS, *STATE_INPUT_KEYS, "release_after_librations"},
            "estimator": {*SENSOR_KEYS, *EVIDENCE_KEYS},
            "recorder": set(schema.KEYS),
            "reel_driver": {"reel_rate_max_mps", "reel_accel_max_mps2", "reel_length_min_m",
                            "reel_length_max_m", "initial_length_m", "control_rate_hz"}}
    for node, keys in need.items():
        assert keys <= set(schema.mission_keys(node)), (node, keys - set(schema.mission_keys(node)))
    assert all(p.read_only for p in schema.node_parameters("recorder").values() if p.mission)


def test_the_names_the_code_uses_are_the_tables_choices():
    from tether_deployer.bag.writer import STORAGES
    from tether_deployer.core.atmosphere import ATMOSPHERE_MODELS
    from tether_deployer.core.constants import EARTH_RADIUS_M
    from tether_deployer.nodes.joint_states import JOINT_TYPES
    from tether_deployer.nodes.topics import TIME_MODES
    from tether_deployer.onboard.plant import REEL_SOURCES

    assert schema.NODE_BY_NAME["time_mode"].choices == tuple(TIME_MODES)
    assert schema.NODE_BY_NAME["storage"].choices == tuple(STORAGES)
    assert schema.NODE_BY_NAME["reel_joint_type"].choices == JOINT_TYPES
    assert schema.NODE_BY_NAME["reel_source"].choices == REEL_SOURCES
    assert set(schema.ATMOSPHERES) == set(ATMOSPHERE_MODELS)
    assert schema.BY_NAME["orbit_radius_m"].low == EARTH_RADIUS_M


# -- an undeclared key is an error, never a default -------------------------------------------
def test_an_undeclared_key_is_refused_by_name():
    with pytest.raises(ValueError, match="^plant: lamda_m: not a parameter of the plant node"):
        params.check_node_parameters("plant", {"lamda_m": 600.0})
    with pytest.raises(ValueError, match="^controller: initial_amplitude_deg: not a parameter"):
        schema.node_parameter("controller", "initial_amplitude_deg")
    with pytest.raises(ValueError, match="^lamda_m: unknown parameter"):
        config.coerce("lamda_m", "600")
    with pytest.raises(ValueError, match="^time_mode: a key of the nodes plant, controller"):
        config.parse_set("time_mode=realtime")
    with pytest.raises(ValueError, match="^reel_driver: reel_rate_max_mps: a mission key"):
        params.check_node_parameters("reel_driver", {"reel_rate_max_mps": 1.0})
    with pytest.raises(ValueError, match="^nobody: no such node"):
        schema.node_parameters("nobody")


@pytest.mark.parametrize("args, message", [
    (["--driver", "latncy_s=0.01"], "--driver: reel_driver: latncy_s: not a parameter of the "
                                    "reel_driver node"),
    (["--plant", "reel_source=encoder"], "--plant: plant: reel_source: must be one of model, "
                                         "joint_states, got 'encoder'"),
    (["--driver", "counts_per_rev=-1"], "--driver: reel_driver: counts_per_rev: must be in "
                                        "[0, 1073741824], got -1"),
])
def test_hil_refuses_a_driver_or_plant_key_the_table_refuses_before_any_process(
        args, message, capsys):
    """hil passed --driver / --plant to its processes unchecked: a typo was ignored by rclpy
    and the node ran on its default."""
    from tether_deployer import cli

    assert cli.main(["hil", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"tether-deployer: error: {message}", err


def test_a_node_names_a_key_it_does_not_declare(graph):
    """A node's MissionConfig took every key it does not declare from the defaults, silently:
    the release logic read lambda_m as 750 whatever the file said. Now reading one is an error
    naming node and key; the declared keys read as given, and every rule still runs."""
    from tether_deployer.nodes.release_logic import ReleaseLogicNode

    node = graph.add(ReleaseLogicNode(context=graph.context, parameter_overrides=[
        Parameter("target_amplitude_deg", value=60.0)]))
    with pytest.raises(KeyError, match="release_logic: lambda_m: not a parameter of the "
                                       "release_logic node"):
        node.params["lambda_m"]
    cfg = node.params.mission_config()
    assert cfg.target_amplitude_deg == 60.0 and cfg.orbit == MissionConfig().orbit
    with pytest.raises(params.UndeclaredParameter, match="^release_logic: lambda_m: read by "
                                                         "the release_logic node"):
        cfg.lambda_m  # noqa: B018 - the read is the test
    with pytest.raises(params.UndeclaredParameter):
        getattr(cfg, "lambda_m", 750.0)  # not taken as absent
    assert cfg.replace(target_amplitude_deg=50.0).target_amplitude_deg == 50.0
    assert "lambda_m" not in cfg.as_dict() and "lambda_m" not in repr(cfg)
    with pytest.raises(params.UndeclaredParameter, match="^release_logic: lambda_m: not "
                                                         "declared"):
        params.node_config("release_logic", {"lambda_m": 600.0})
    with pytest.raises(ValueError, match="^target_amplitude_deg: must be in"):
        params.node_config("release_logic", {"target_amplitude_deg": 95.0})


# -- the table's own form -------------------------------------------------------------------
TEXT = """\
nodes: [a, b]
every_mission_key: []
mission:
  x_m:
    type: double
    unit: m
    default_value: 1.0
    validation: {{gt<>: [0.0], lt_eq<>: [10.0]}}
    nodes: [a]
    description: x
node:
  y:
{row}
"""


@pytest.mark.parametrize("row, message", [
    ("    type: double\n    default_value: 1.0\n    description: y\n"
     "    validation: {bounds<>: [0.0, 2.0]}", "y: a number needs its unit"),
    ("    type: double\n    unit: s\n    default_value: 1.0\n    description: y", "y: a number "
     "needs both bounds"),
    ("    type: double\n    unit: s\n    default_value: 3.0\n    description: y\n"
     "    validation: {bounds<>: [0.0, 2.0]}", "y: default_value: y: must be in [0, 2] s"),
    ("    type: double\n    unit: s\n    default_value: 1.0\n    description: y\n"
     "    validation: {bounds<>: [0.0, 1e6]}", "y: bound '1e6' is not a number"),
    ("    type: float\n    default_value: 1.0\n    description: y", "y: type must be one of"),
    ("    type: string\n    default_value: z\n    description: y\n    nodes: [c]",
     "y: no node 'c'"),
    ("    type: string\n    default_value: z\n    description: y\n    nodes: {a: {unit: m}}",
     "y: a: a node may override default_value, read_only only"),
    ("    type: string\n    default_value: z\n    description: y\n    validation: {sz<>: [1]}",
     "y: unknown validator 'sz<>'"),
    ("    type: string\n    default_value: z\n    descripton: y", "y: a row has the fields"),
    ("    type: string\n    default_value: z\n    description: y\n"
     "    validation: {one_of<>: [[p, q]]}", "y: default_value: y: must be one of p, q"),
])
def test_a_malformed_row_is_refused_naming_it(row, message):
    with pytest.raises(ValueError) as exc:
        schema.load_table(TEXT.format(row=row))
    assert str(exc.value).startswith(f"parameters.yaml: {message}"), str(exc.value)


def test_a_wellformed_table_gives_typed_rows():
    mission, node, nodes, _every = schema.load_table(TEXT.format(
        row="    type: int\n    unit: '1'\n    default_value: 2\n    read_only: false\n"
            "    validation: {bounds<>: [0, 5]}\n    nodes: {a: {}, b: {default_value: 3}}\n"
            "    description: y"))
    (x,), (y,) = mission, node
    assert (x.kind, x.low, x.low_inclusive, x.high, x.high_inclusive) == ("float", 0.0, False,
                                                                          10.0, True)
    assert x.mission and not y.mission and nodes == ("a", "b")
    assert (y.kind, y.default, y.read_only, y.for_node("b").default) == ("int", 2, False, 3)


def test_the_table_is_package_data():
    text = (ROOT / "setup.py").read_text()
    assert '"parameters.yaml"' in text and "package_data" in text
    assert (PACKAGE / schema.TABLE_FILE).is_file()


# -- the nodes' descriptors, from the table, on real nodes -----------------------------------
def _declared(node) -> set[str]:
    rclpy_own = {"use_sim_time", "start_type_description_service"}  # rclpy declares them
    return set(node.list_parameters([], 0).names) - rclpy_own


def test_every_nodes_descriptors_are_its_rows(graph, tmp_path, monkeypatch):
    """Each node of the table, started for real: it declares exactly the table's keys for it,
    each with the descriptor its row makes (type, description with unit and rule, range,
    read_only, constraints), and a change the row refuses is refused with the row's reason."""
    monkeypatch.chdir(tmp_path)  # (the recorder's bag)
    for module_name, class_name in params.NODE_MODULES:
        cls = getattr(importlib.import_module(f"tether_deployer.nodes.{module_name}"),
                      class_name)
        overrides = [Parameter("bag", value=str(tmp_path / "bag"))] if (
            module_name == "recorder") else []
        node = graph.add(cls(context=graph.context, parameter_overrides=overrides))
        rows = schema.node_parameters(cls.NODE_NAME)
        assert _declared(node) == set(rows), cls.NODE_NAME
        for name, row in rows.items():
            d = node.describe_parameter(name)
            assert d.type == ROS_TYPES[row.kind], (cls.NODE_NAME, name)
            assert d.description == row.long_description(), (cls.NODE_NAME, name)
            assert d.read_only == row.read_only, (cls.NODE_NAME, name)
            ranges = {"float": d.floating_point_range, "int": d.integer_range}.get(row.kind, [])
            assert [(r.from_value, r.to_value) for r in ranges] == (
                [(row.low, row.high)] if row.numeric else []), (cls.NODE_NAME, name)
            assert d.additional_constraints == params.descriptor(row).additional_constraints
            if name != "bag":  # (given above)
                assert node.get_parameter(name).value == row.default, (cls.NODE_NAME, name)
    driver = graph.nodes[-1]
    assert driver.get_parameter("ros2_control_controller_name").value == (
        "reel_velocity_controller")
    assert driver.describe_parameter("lockstep_resends").read_only


def test_a_remote_client_reads_the_tables_descriptor_and_a_refused_change(graph):
    """Through the parameter services, as `ros2 param describe` / `set` see them."""
    from rclpy.parameter_client import AsyncParameterClient

    from tether_deployer.nodes.plant import PlantNode

    graph.add(PlantNode(context=graph.context))
    client = AsyncParameterClient(graph.probe, "plant")
    assert graph.spin_until(lambda: client.services_are_ready(), 10.0)
    future = client.describe_parameters(["reel_source", "command_timeout_s", "speedup"])
    assert graph.spin_until(future.done)
    got = {d.name: d for d in future.result().descriptors}
    for name, d in got.items():
        row = schema.node_parameter("plant", name)
        assert (d.description, d.read_only) == (row.long_description(), row.read_only), name
    assert got["reel_source"].additional_constraints == "one of model, joint_states"
    assert got["command_timeout_s"].floating_point_range[0].to_value == 3600.0
    future = client.set_parameters([Parameter("command_timeout_s", value=-1.0)])
    assert graph.spin_until(future.done)
    assert not future.result().results[0].successful


def test_a_docs_table_that_quotes_a_default_quotes_the_tables():
    """docs/delivery.md gives the capsule's defaults with their sources: each one is the
    table's (to its 4 shown digits), so a change of a default cannot leave the docs behind."""
    quoted = 0
    for path in sorted((ROOT / "docs").rglob("*.md")):
        for key, value in re.findall(r"^\| `(\w+)` \| ([-+0-9.e]+)[ |]", path.read_text(), re.M):
            row = schema.BY_NAME.get(key) or schema.NODE_BY_NAME.get(key)
            if row is None or not row.numeric or path.name == "interfaces.md":
                continue
            assert float(value) == pytest.approx(row.default, rel=5e-4), (path.name, key)
            quoted += 1
    assert quoted >= 4


def test_a_row_written_twice_or_a_double_default_without_a_dot_is_refused():
    """PyYAML keeps the last of two equal keys silently; a double's default 1 would make an
    int field of MissionConfig."""
    twice = TEXT.format(row="    type: string\n    default_value: z\n    description: y") + (
        "  y:\n    type: string\n    default_value: w\n    description: y2\n")
    with pytest.raises(ValueError, match="^parameters.yaml: y: written twice"):
        schema.load_table(twice)
    with pytest.raises(ValueError, match="^parameters.yaml: y: default_value: a double's"):
        schema.load_table(TEXT.format(row="    type: double\n    unit: s\n    default_value: 1\n"
                                          "    validation: {bounds<>: [0.0, 2.0]}\n"
                                          "    description: y"))


def test_the_launch_files_take_their_arguments_defaults_from_the_table():
    """hil.launch.py and mission.launch.py wrote the defaults and descriptions of eight node
    keys again (DeclareLaunchArgument("spool_radius_m", default_value="0.1", ...)). Now no
    launch argument named after a table key is written out; each comes from launch_argument,
    whose node and key the table has."""
    every = set(schema.KEYS) | set(schema.NODE_BY_NAME)
    taken = []
    for path in sorted((ROOT / "launch").glob("*.launch.py")):
        for call in ast.walk(ast.parse(path.read_text())):
            if not isinstance(call, ast.Call):
                continue
            name = getattr(call.func, "id", getattr(call.func, "attr", ""))
            args = [a.value for a in call.args if isinstance(a, ast.Constant)]
            if name == "DeclareLaunchArgument" and args:
                assert args[0] not in every, f"{path.name}: {args[0]} written again"
            if name == "launch_argument":
                got = schema.launch_argument(*args)
                row = schema.node_parameter(args[0], args[1])
                assert got["name"] == args[1] and got["description"].endswith(
                    row.long_description())
                taken.append(args[1])
    assert {"spool_radius_m", "counts_per_rev", "time_mode", "speedup"} <= set(taken)
    assert schema.launch_argument("reel_driver", "spool_radius_m")["default_value"] == "0.1"
    assert schema.launch_argument("plant", "publish_clock")["default_value"] == "true"
    assert schema.launch_argument("plant", "time_mode")["choices"] == ["lockstep", "realtime"]
