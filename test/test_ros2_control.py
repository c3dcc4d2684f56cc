"""The ros2_control output (a velocity command) and a dynamic deployment's brake stage
(MODE_BRAKE): refused together by name, in the node (ros2 launch, ros2 run) and in the command
line (test_param_files), since 0.0 on /<name>/commands stopped a velocity joint mid-payout."""

import pytest
from rclpy.parameter import Parameter

from tether_deployer.nodes.controller import ControllerNode
from tether_deployer.nodes.params import check_ros2_control


def test_the_rule_names_the_key():
    check_ros2_control({"deployment": "dynamic", "ros2_control_controller_name": ""})
    check_ros2_control({"deployment": "static", "ros2_control_controller_name": "reel"})
    with pytest.raises(ValueError, match="^ros2_control_controller_name: .*MODE_BRAKE"):
        check_ros2_control({"deployment": "dynamic", "ros2_control_controller_name": "reel"})


def test_the_controller_refuses_the_ros2_control_output_with_a_brake_deployment(graph):
    name = Parameter("ros2_control_controller_name", value="reel_velocity_controller")
    with pytest.raises(ValueError, match="^ros2_control_controller_name: .*dynamic"):
        ControllerNode(context=graph.context, parameter_overrides=[
            Parameter("deployment", value="dynamic"), name])
    graph.add(ControllerNode(context=graph.context, parameter_overrides=[
        Parameter("deployment", value="static"), name]))
