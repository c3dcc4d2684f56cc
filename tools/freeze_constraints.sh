#!/usr/bin/env bash
# Regenerate constraints.txt from a working venv (default .venv): every distribution pip
# installed, pinned. The egg-info records that the ROS wheels drop into site-packages (rclpy,
# std_msgs, ... with no RECORD) are not on PyPI and are left out.
# Usage: tools/freeze_constraints.sh [VENV] > constraints.txt
set -euo pipefail
venv="${1:-.venv}"
echo "# Versions that install and work together (Python 3.11, x86_64), from tools/freeze_constraints.sh."
echo "# Used as pip -c constraints.txt by tools/setup_venv.sh; the direct pins are in requirements.txt."
"$venv/bin/python" - <<'PY'
import importlib.metadata as md

pins = {}
for dist in md.distributions():
    if (dist.read_text("INSTALLER") or "").strip() != "pip":
        continue
    name = dist.metadata["Name"]
    if name.lower() in {"tether-deployer", "tether_deployer"}:
        continue
    pins[name.lower()] = f"{name}=={dist.version}"
for key in sorted(pins):
    print(pins[key])
PY
