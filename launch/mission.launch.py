"""The mission as three processes: plant, controller and release logic, one parameter file.

    ros2 launch tether_deployer mission.launch.py
    ros2 launch tether_deployer mission.launch.py time_mode:=realtime speedup:=50.0
    ros2 launch tether_deployer mission.launch.py params_file:=/path/to/mission.yaml
    ros2 launch tether_deployer mission.launch.py params_file:=.../config/sensors.yaml \
        estimator:=true

Every node reads the same ROS 2 parameter file (default: config/aslanov2015.yaml from the
package share); each declares only the keys it uses. In lockstep (the default) the plant waits
for both subscribers of tether/state (controller and release logic) before it publishes the
first state, and the mission runs as fast as the three processes allow, in simulated time. See
docs/interfaces.md. estimator:=true adds the estimator node, for a parameter file with
state_source estimate or measured (the controller and the release logic then read
tether/state_estimate; the plant's tether/state has the estimator and the release logic as its
two subscribers).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from launch import LaunchDescription
from tether_deployer.core.schema import launch_argument


def generate_launch_description():
    share = get_package_share_directory("tether_deployer")
    params_file = LaunchConfiguration("params_file")
    time_mode = LaunchConfiguration("time_mode")
    speedup = ParameterValue(LaunchConfiguration("speedup"), value_type=float)
    common = {"time_mode": time_mode}
    timed = {"time_mode": time_mode, "speedup": speedup}

    return LaunchDescription([
        DeclareLaunchArgument(
            "params_file", default_value=os.path.join(share, "config", "aslanov2015.yaml"),
            description="ROS 2 parameter file of the mission (MissionConfig keys)"),
        DeclareLaunchArgument(**launch_argument("plant", "time_mode")),  # the table's
        DeclareLaunchArgument(**launch_argument("plant", "speedup")),
        Node(package="tether_deployer", executable="plant", name="plant", output="screen",
             parameters=[params_file, timed, {"lockstep_wait_subscribers": 2}]),
        Node(package="tether_deployer", executable="controller", name="controller",
             output="screen", parameters=[params_file, timed]),
        Node(package="tether_deployer", executable="release_logic", name="release_logic",
             output="screen", parameters=[params_file, common]),
        DeclareLaunchArgument(
            "estimator", default_value="false",
            description="also run the estimator node (params_file with state_source estimate)"),
        Node(package="tether_deployer", executable="estimator", name="estimator",
             output="screen", parameters=[params_file, common],
             condition=IfCondition(LaunchConfiguration("estimator"))),
    ])
