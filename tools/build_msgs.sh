#!/usr/bin/env bash
# Build the interface package msg_defs/ (tether_deployer_msgs) with plain CMake and install it
# into the venv prefix, so that `from tether_deployer_msgs.msg import TetherState` works with
# the venv's python and no environment variables.
#
# Wheels mode: ament/rosidl come from the PyPI wheels in the venv; their
#   share/*/cmake/*__rosidl_generator_pyExport.cmake files are fixed first
#   (tools/fix_rosidl_paths.py, idempotent).
# System-ROS mode (see tools/ros_mode.sh): ament/rosidl come from the sourced ROS 2 install;
#   the result still goes into the venv prefix.
# Usage: tools/build_msgs.sh [VENV] [BUILD_DIR]
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$(cd "${1:-.venv}" && pwd)"
build="${2:-$here/build/msg_defs}"
mode="$(bash "$here/tools/ros_mode.sh")"
py="$venv/bin/python"
jobs="$(nproc 2>/dev/null || echo 2)"

if [ "$mode" = wheels ]; then
    "$py" "$here/tools/fix_rosidl_paths.py" "$venv"
    export CMAKE_PREFIX_PATH="$venv"
    export AMENT_PREFIX_PATH="$venv"
else
    export CMAKE_PREFIX_PATH="$venv:${AMENT_PREFIX_PATH:-}${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
    export AMENT_PREFIX_PATH="$venv:${AMENT_PREFIX_PATH:-}"
fi

# A build folder configured for another venv (or a recreated one) is not reused.
if [ -f "$build/CMakeCache.txt" ] && [ "$venv/pyvenv.cfg" -nt "$build/CMakeCache.txt" ]; then
    rm -rf "$build"
fi

echo "build_msgs: mode=$mode venv=$venv build=$build"
mkdir -p "$(dirname "$build")"
cmake -S "$here/msg_defs" -B "$build" \
    -DCMAKE_INSTALL_PREFIX="$venv" \
    -DCMAKE_BUILD_TYPE=Release \
    -DPython3_EXECUTABLE="$py" \
    -DBUILD_TESTING=OFF \
    --log-level=WARNING >"$build.configure.log" 2>&1 || { cat "$build.configure.log"; exit 1; }
cmake --build "$build" --parallel "$jobs" >"$build.build.log" 2>&1 || { tail -n 80 "$build.build.log"; exit 1; }
cmake --install "$build" >"$build.install.log" 2>&1 || { cat "$build.install.log"; exit 1; }

# The proof: import and use the generated type with the venv's python (in wheels mode with no
# ROS variables set at all).
check=("$py")
if [ "$mode" = wheels ]; then
    check=(env -u LD_LIBRARY_PATH -u AMENT_PREFIX_PATH -u CMAKE_PREFIX_PATH -u PYTHONPATH
        -u _ROS_WHEELS_BOOTSTRAP_COMPLETE "$py")
fi
"${check[@]}" -c '
from rclpy.serialization import deserialize_message, serialize_message
from tether_deployer_msgs.msg import TetherState
m = TetherState(step=7, length_m=1.5)
assert deserialize_message(serialize_message(m), TetherState) == m
print("build_msgs: tether_deployer_msgs installed and importable")
'
