#!/usr/bin/env bash
# Create the virtual environment VENV (default .venv) and install requirements.txt into it.
#
# Two modes:
#   wheels      (default) ROS 2 Jazzy comes from the PyPI wheels listed in requirements.txt.
#   system-ros  when ROS_DISTRO is set and `python3 -c 'import rclpy'` works (a sourced ROS 2
#               install): the venv is made with --system-site-packages, the ros-jazzy-* wheels
#               are skipped and numpy is held at the system's version (the ROS Python extensions
#               were compiled against it). ros-wheels-bootstrapper is still installed: it puts
#               $VENV/lib on LD_LIBRARY_PATH, where the tether_deployer_msgs libraries go.
# Usage: tools/setup_venv.sh [VENV]
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${1:-.venv}"
mode="$(bash "$here/tools/ros_mode.sh")"
python="${PYTHON:-python3}"

echo "setup_venv: mode=$mode venv=$venv"
if [ "$mode" = system-ros ]; then
    "$python" -m venv --clear --system-site-packages "$venv"
else
    "$python" -m venv --clear "$venv"
fi

pip=("$venv/bin/python" -m pip --disable-pip-version-check)
reqs="$here/requirements.txt"
constraints=("-c" "$here/constraints.txt")
if [ "$mode" = system-ros ]; then
    filtered="$venv/requirements-system-ros.txt"
    grep -v -E '^\s*(ros-jazzy-|numpy==)' "$reqs" > "$filtered"
    echo "ros-wheels-bootstrapper==0.1.2" >> "$filtered"
    sys_numpy="$("$python" -c 'import numpy; print(numpy.__version__)')"
    echo "numpy==$sys_numpy" > "$venv/constraints-system-ros.txt"
    # constraints.txt pins the wheels' numpy; use only the system's numpy pin here.
    constraints=("-c" "$venv/constraints-system-ros.txt")
    reqs="$filtered"
fi

# (The grep drops a warning this machine's pip configuration prints once per package.)
"${pip[@]}" install --quiet "${constraints[@]}" -r "$reqs" 2>&1 \
    | { grep -v 'is ignored: it is neither a file nor a directory' || true; }
echo "setup_venv: done"
