#!/usr/bin/env bash
# Print "system-ros" when a ROS 2 install is sourced (ROS_DISTRO set and `python3 -c 'import
# rclpy'` works), else "wheels" (ROS 2 Jazzy from PyPI wheels in .venv).
set -uo pipefail
if [ -n "${ROS_DISTRO:-}" ] && "${PYTHON:-python3}" -c 'import rclpy' >/dev/null 2>&1; then
    echo system-ros
else
    echo wheels
fi
