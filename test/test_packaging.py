"""package.xml names what the code imports (by rosdep key), the licence file matches its licence
field, and docs/colcon.md says how a ROS user gets what has no rosdep key."""

import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Each import of the installed package and its launch files -> its rosdep key (None: no key,
# installed with pip as docs/colcon.md says).
ROSDEP_KEYS = {
    "rclpy": "rclpy", "rcl_interfaces": "rcl_interfaces", "launch": "launch",
    "launch_ros": "launch_ros", "ament_index_python": "ament_index_python",
    "std_msgs": "std_msgs", "geometry_msgs": "geometry_msgs", "std_srvs": "std_srvs",
    "diagnostic_msgs": "diagnostic_msgs", "rosgraph_msgs": "rosgraph_msgs",
    "lifecycle_msgs": "lifecycle_msgs", "sensor_msgs": "sensor_msgs",
    "visualization_msgs": "visualization_msgs",
    "builtin_interfaces": "builtin_interfaces", "tether_deployer_msgs": "tether_deployer_msgs",
    "numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib", "rosbags": None, "mcap": None,
    # tether-deployer montecarlo and the entry to the ground: pip, at requirements.txt's pins
    "dask": None, "distributed": None, "pyarrow": None, "ambiance": None,
    "tqdm": "python3-tqdm",  # montecarlo's progress (package.xml lacked it)
    "numba": "python3-numba",  # core.beads_kernel (core.beads falls back to numpy without it)
    "foxglove": None,  # foxglove-sdk: the live view (nodes/live_view.py), pip only
}
NO_ROSDEP_KEY = ("rosbags", "mcap", "dask", "distributed", "pyarrow", "ambiance",
                 "foxglove-sdk")


def imported_modules() -> set[str]:
    files = [*(ROOT / "tether_deployer").rglob("*.py"), *(ROOT / "launch").glob("*.py")]
    names = set()
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names) - {"tether_deployer"}


def exec_depends() -> set[str]:
    root = ET.parse(ROOT / "package.xml").getroot()
    return {e.text.strip() for tag in ("exec_depend", "depend") for e in root.iter(tag)}


def test_package_xml_names_every_import_by_its_rosdep_key():
    """launch, launch_ros, ament_index_python, rcl_interfaces and matplotlib were missing."""
    imports = imported_modules()
    unknown = imports - set(ROSDEP_KEYS)
    assert not unknown, f"add these imports' rosdep keys to ROSDEP_KEYS: {sorted(unknown)}"
    missing = {ROSDEP_KEYS[m] for m in imports if ROSDEP_KEYS[m]} - exec_depends()
    assert not missing, f"package.xml lacks exec_depend {sorted(missing)}"


def test_the_licence_file_is_the_apache_2_text_package_xml_names():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.findtext("license") == "Apache-2.0"
    assert "license=\"Apache-2.0\"" in (ROOT / "setup.py").read_text()
    text = (ROOT / "LICENSE").read_text()
    assert "Apache License" in text and "Version 2.0, January 2004" in text
    assert "END OF TERMS AND CONDITIONS" in text


def test_the_readme_installs_what_has_no_rosdep_key_at_the_pinned_versions():
    pins = dict(re.findall(r"^([A-Za-z0-9_.-]+)==(\S+)", (ROOT / "requirements.txt").read_text(),
                           re.MULTILINE))
    readme = (ROOT / "docs" / "colcon.md").read_text()
    colcon = readme[readme.index("# Building with colcon"):]
    assert (f"pip install rosbags=={pins['rosbags']} mcap=={pins['mcap']}" in colcon)
    for name in NO_ROSDEP_KEY:
        assert f"{name}=={pins[name]}" in colcon, name


def test_the_readme_names_every_python_package_rosdep_installs():
    """The README's rosdep list omitted numba."""
    readme = (ROOT / "docs" / "colcon.md").read_text()
    colcon = " ".join(readme[readme.index("# Building with colcon"):].split())
    listed = colcon[colcon.index("`rosdep` installs what `package.xml` names"):]
    listed = listed[:listed.index(")")]
    for key in sorted(k for k in exec_depends() if k.startswith("python3-")):
        assert "-" + key.removeprefix("python3-") in listed, key  # python3-numpy, -scipy, ...


def setup_data_files() -> dict[str, list[str]]:
    """setup.py's data_files (what colcon installs into share/), setup() itself not run."""
    import setuptools

    got = {}
    saved = setuptools.setup
    setuptools.setup = lambda **kwargs: got.update(kwargs)
    try:
        code = compile((ROOT / "setup.py").read_text(), "setup.py", "exec")
        cwd = Path.cwd()
        import os

        os.chdir(ROOT)  # its globs are relative, as colcon runs it
        try:
            exec(code, {"__name__": "__main__"})
        finally:
            os.chdir(cwd)
    finally:
        setuptools.setup = saved
    return {dest: list(files) for dest, files in got["data_files"]}


def test_colcon_installs_every_config_file_with_the_foxglove_layout():
    """setup.py took config/*.yaml only: the Foxglove layout was not installed."""
    installed = setup_data_files()["share/tether_deployer/config"]
    present = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "config").iterdir()
                     if p.is_file())
    assert "config/foxglove_layout.json" in installed
    assert sorted(installed) == present


# the topics of config/foxglove_layout.json and their types
LAYOUT_TYPES = {"/tether/state": ("tether_deployer_msgs.msg", "TetherState"),
                "/reel/command": ("tether_deployer_msgs.msg", "ReelCommand"),
                "/reel_velocity_controller/commands": ("std_msgs.msg", "Float64MultiArray"),
                "/joint_states": ("sensor_msgs.msg", "JointState"),
                "/diagnostics": ("diagnostic_msgs.msg", "DiagnosticArray")}


def test_the_foxglove_layout_plots_on_one_time_base():
    """Its plots mixed header stamps in simulated time (tether/state) with wall time
    (/diagnostics), and took headerStamp of a Float64MultiArray, which has no header."""
    import importlib
    import json

    layout = json.loads((ROOT / "config" / "foxglove_layout.json").read_text())
    paths = [p for panel in layout["configById"].values() for p in panel.get("paths", [])]
    assert paths
    assert {p["timestampMethod"] for p in paths} == {"receiveTime"}  # the log time, for all
    for p in paths:
        topic = "/" + p["value"].lstrip("/").split(".")[0]
        module, name = LAYOUT_TYPES[topic]
        msg = getattr(importlib.import_module(module), name)()
        assert p["timestampMethod"] != "headerStamp" or hasattr(msg, "header"), p["value"]
