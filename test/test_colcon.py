"""Both packages build with colcon in a scratch workspace (tools/colcon_check.sh); about 15 s."""

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "tools" / "colcon_check.sh"
VENV = Path(sys.prefix)
SCRIPTS = ["tether-deployer", "plant", "controller", "release_logic", "recorder"]


def test_colcon_builds_both_packages(tmp_path):
    ws = tmp_path / "ws"
    proc = subprocess.run(
        ["bash", str(SCRIPT), str(ws)],
        env={**os.environ, "VENV": str(VENV)},
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr

    scripts_dir = ws / "install" / "tether_deployer" / "lib" / "tether_deployer"
    for name in SCRIPTS:
        script = scripts_dir / name
        assert script.is_file(), f"missing console script {script}"
        assert script.stat().st_mode & 0o111, f"not executable: {script}"
    share = ws / "install" / "tether_deployer" / "share"
    assert (share / "tether_deployer" / "package.xml").is_file()
    assert (share / "ament_index" / "resource_index" / "packages" / "tether_deployer").is_file()

    msgs = ws / "install" / "tether_deployer_msgs"
    site = sorted(msgs.glob("lib/python3*/site-packages/tether_deployer_msgs"))
    assert site, f"no python module under {msgs}/lib"
    for module in ("_tether_state.py", "_reel_command.py", "_separation.py"):
        assert (site[0] / "msg" / module).is_file()
    assert list(site[0].glob("tether_deployer_msgs_s__rosidl_typesupport_c*.so"))
