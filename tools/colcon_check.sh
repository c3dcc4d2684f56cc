#!/usr/bin/env bash
# Build both packages of this repository with colcon in a scratch workspace and check the result.
#
#   WS/src/tether_deployer/            <- a copy of this repository (ament_python, package.xml at top)
#   WS/src/tether_deployer/msg_defs/   <- tether_deployer_msgs (ament_cmake)
#
# colcon stops crawling at a folder holding a package.xml, so it never looks below the root
# package into msg_defs/. The msg package is named as a second base path:
#   colcon build --base-paths src src/tether_deployer/msg_defs
# (any other packages under src/ are still found by the first base path).
#
# ROS comes from the venv (PyPI wheels, after `make msgs`) unless a ROS 2 install is sourced.
# Usage: tools/colcon_check.sh [WORKSPACE] (default: a temporary folder, removed afterwards)
# Env:   VENV (default: <repo>/.venv)
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$(cd "${VENV:-$here/.venv}" && pwd)"
mode="$(bash "$here/tools/ros_mode.sh")"

if [ $# -ge 1 ]; then
    ws="$1"
    mkdir -p "$ws"
    ws="$(cd "$ws" && pwd)"
else
    ws="$(mktemp -d "${TMPDIR:-/tmp}/tether_colcon.XXXXXX")"
    trap 'rm -rf "$ws"' EXIT
fi

# 1. workspace: src/tether_deployer = the repository's sources (no venv, builds or outputs)
rm -rf "$ws/src" "$ws/build" "$ws/install" "$ws/log"
mkdir -p "$ws/src/tether_deployer"
tar -C "$here" \
    --exclude=./.git --exclude=./.venv --exclude=./build --exclude=./install --exclude=./log \
    --exclude=./out --exclude='*.egg-info' --exclude=__pycache__ --exclude=.pytest_cache \
    --exclude=.ruff_cache -cf - . | tar -C "$ws/src/tether_deployer" -xf -

# 2. colcon build of both packages
if [ "$mode" = wheels ]; then
    colcon="$venv/bin/colcon"
    "$venv/bin/python" "$here/tools/fix_rosidl_paths.py" "$venv" >/dev/null
    export AMENT_PREFIX_PATH="$venv"
    export CMAKE_PREFIX_PATH="$venv"
    py="$venv/bin/python"
else
    colcon="$(command -v colcon || echo "$venv/bin/colcon")"
    py="$(command -v python3)"
fi
echo "colcon_check: mode=$mode workspace=$ws"
cd "$ws"
if ! "$colcon" --log-base log build \
        --base-paths src src/tether_deployer/msg_defs \
        --event-handlers console_direct+ \
        --cmake-args -DPython3_EXECUTABLE="$py" -DBUILD_TESTING=OFF \
        >"$ws/colcon_build.log" 2>&1; then
    tail -n 60 "$ws/colcon_build.log"
    echo "colcon_check: colcon build failed (full log: $ws/colcon_build.log)" >&2
    exit 1
fi
grep -E '^(Summary|Finished)' "$ws/colcon_build.log" || true

# 3. the files ros2 run / ros2 launch and Python imports need
fail=0
need() { if [ ! -e "$1" ]; then echo "colcon_check: MISSING $1" >&2; fail=1; fi; }
needx() { if [ ! -x "$1" ]; then echo "colcon_check: MISSING (executable) $1" >&2; fail=1; fi; }
for s in tether-deployer plant controller release_logic recorder; do
    needx install/tether_deployer/lib/tether_deployer/$s
done
need install/tether_deployer/share/ament_index/resource_index/packages/tether_deployer
need install/tether_deployer/share/tether_deployer/package.xml
tdpy="$(ls -d install/tether_deployer/lib/python3*/site-packages 2>/dev/null | head -n 1)"
need "${tdpy:-x}/tether_deployer/parameters.yaml"  # the parameter table (package data)
pydir="$(ls -d install/tether_deployer_msgs/lib/python3*/site-packages 2>/dev/null | head -n 1)"
need "${pydir:-install/tether_deployer_msgs/lib/python3.X/site-packages}/tether_deployer_msgs/msg/_tether_state.py"
need "${pydir:-x}/tether_deployer_msgs/msg/_reel_command.py"
need "${pydir:-x}/tether_deployer_msgs/msg/_separation.py"
need install/tether_deployer_msgs/share/ament_index/resource_index/packages/tether_deployer_msgs
need install/tether_deployer_msgs/share/tether_deployer_msgs/msg/TetherState.msg
[ "$fail" = 0 ] || exit 1

# 4. the colcon-built message package works from the workspace's own setup script
set +u
# shellcheck disable=SC1091  # (setup.sh: colcon-bash, which writes setup.bash, is not installed)
. install/setup.sh
set -u
"$py" -c '
import tether_deployer_msgs, sys
from rclpy.serialization import deserialize_message, serialize_message
from tether_deployer_msgs.msg import ReelCommand
assert "/install/tether_deployer_msgs/" in tether_deployer_msgs.__file__, tether_deployer_msgs.__file__
m = ReelCommand(mode=ReelCommand.MODE_HOLD, sequence=3)
assert deserialize_message(serialize_message(m), ReelCommand) == m
'
echo "colcon_check: OK (both packages built; console scripts in install/tether_deployer/lib/tether_deployer)"
