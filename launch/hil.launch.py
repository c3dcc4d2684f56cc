"""Hardware in the loop: the plant in reel-feedback mode, controller, release logic and a reel.

    ros2 launch tether_deployer hil.launch.py                                  # emulated reel
    ros2 launch tether_deployer hil.launch.py time_mode:=realtime speedup:=1.0
    ros2 launch tether_deployer hil.launch.py use_emulator:=false \\
        ros2_control_controller_name:=reel_velocity_controller                 # a real reel

The plant takes the reel length and rate from /joint_states (reel_source 'joint_states'); the
reel is `reel_driver` (use_emulator true, the default: core.reel_motor's model, its lags and
encoder from the launch arguments below) or a real reel's ros2_control stack (use_emulator
false: its joint_state_broadcaster publishes /joint_states, its forward_command_controller takes
/<ros2_control_controller_name>/commands, which the controller then also publishes). In lockstep
the plant waits for three subscribers of tether/state (controller, release logic, reel driver);
with a real reel use realtime (speedup 1). docs/hil.md is the bring-up guide.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from launch import LaunchDescription
from tether_deployer.core.schema import launch_argument


def generate_launch_description():
    share = get_package_share_directory("tether_deployer")
    params_file = LaunchConfiguration("params_file")
    joint = {"reel_joint_name": LaunchConfiguration("reel_joint_name"),
             "reel_joint_type": LaunchConfiguration("reel_joint_type"),
             "spool_radius_m": ParameterValue(LaunchConfiguration("spool_radius_m"),
                                              value_type=float)}
    motor = {name: ParameterValue(LaunchConfiguration(name), value_type=kind)
             for name, kind in (("time_constant_s", float), ("latency_s", float),
                                ("counts_per_rev", int))}
    time_mode = LaunchConfiguration("time_mode")
    use_emulator = LaunchConfiguration("use_emulator")
    controller_name = LaunchConfiguration("ros2_control_controller_name")
    speedup = ParameterValue(LaunchConfiguration("speedup"), value_type=float)
    common = {"time_mode": time_mode}
    timed = {"time_mode": time_mode, "speedup": speedup}
    # lockstep: controller, release logic and (emulated) reel driver answer each state
    wait = ParameterValue(PythonExpression(["3 if '", use_emulator, "' == 'true' else 2"]),
                          value_type=int)
    command_source = PythonExpression(
        ["'ros2_control' if '", controller_name, "' else 'reel_command'"])

    return LaunchDescription([
        DeclareLaunchArgument(
            "params_file", default_value=os.path.join(share, "config", "aslanov2015.yaml"),
            description="ROS 2 parameter file of the mission (MissionConfig keys)"),
        DeclareLaunchArgument(**launch_argument("reel_driver", "reel_joint_name")),
        DeclareLaunchArgument(**launch_argument("reel_driver", "reel_joint_type")),
        DeclareLaunchArgument(**launch_argument("reel_driver", "spool_radius_m")),
        DeclareLaunchArgument(**launch_argument("reel_driver", "time_constant_s", "emulator: ")),
        DeclareLaunchArgument(**launch_argument("reel_driver", "latency_s", "emulator: ")),
        DeclareLaunchArgument(**launch_argument("reel_driver", "counts_per_rev", "emulator: ")),
        DeclareLaunchArgument(**launch_argument("reel_driver", "time_mode")),
        DeclareLaunchArgument(**launch_argument("reel_driver", "speedup")),
        DeclareLaunchArgument(
            "use_emulator", default_value="true",
            description="start reel_driver (false: a real reel publishes /joint_states)"),
        DeclareLaunchArgument(**launch_argument("controller", "ros2_control_controller_name")),
        Node(package="tether_deployer", executable="plant", name="plant", output="screen",
             parameters=[params_file, timed, joint,
                         {"reel_source": "joint_states", "lockstep_wait_subscribers": wait,
                          # realtime: no clock and no watchdog periods before the first command
                          "realtime_wait_for_command": True}]),
        Node(package="tether_deployer", executable="controller", name="controller",
             output="screen", parameters=[params_file, timed,
                                          {"ros2_control_controller_name": controller_name}]),
        Node(package="tether_deployer", executable="release_logic", name="release_logic",
             output="screen", parameters=[params_file, common]),
        Node(package="tether_deployer", executable="reel_driver", name="reel_driver",
             output="screen", condition=IfCondition(use_emulator),
             parameters=[params_file, timed, joint, motor,
                         {"command_source": command_source,
                          "ros2_control_controller_name": PythonExpression(
                              ["'", controller_name, "' or 'reel_velocity_controller'"])}]),
    ])
