"""The latency baseline of bench_ros.latency_rows: a bare rclpy process that answers each
TetherState with a ReelCommand carrying its stamp, on the controller's topics, QoS and executor,
and nothing else (no parameters, no lifecycle, no checks, no GC tuning): what rclpy and this
machine allow. Kept apart from bench_ros so that its process stays as small as a bare rclpy
node (bench_ros imports the whole package, scipy included, and a larger heap means longer
collector pauses).

    python bench/bare_answerer.py      # ROS_DOMAIN_ID from the environment
"""

from __future__ import annotations

import rclpy
from rclpy.node import Node
from rclpy.task import Future

from tether_deployer.nodes.runtime import make_executor, spin_until
from tether_deployer.nodes.topics import (
    COMMAND_QOS,
    COMMAND_TOPIC,
    REALTIME,
    STATE_QOS,
    STATE_TOPIC,
)
from tether_deployer_msgs.msg import ReelCommand, TetherState


def main() -> None:
    rclpy.init()
    try:
        node = Node("bare_answerer")
        pub = node.create_publisher(ReelCommand, COMMAND_TOPIC, COMMAND_QOS)
        cmd = ReelCommand()
        cmd.mode = ReelCommand.MODE_RATE

        def on_state(msg):
            cmd.header.stamp = msg.header.stamp
            cmd.sequence += 1
            cmd.reel_rate_mps = -1e3 * msg.alpha_rate_rad_s
            pub.publish(cmd)

        node.create_subscription(TetherState, STATE_TOPIC, on_state, STATE_QOS[REALTIME])
        spinner = make_executor("events")
        spinner.add_node(node)
        spin_until(spinner, Future(), rclpy.get_default_context())
    except KeyboardInterrupt:
        pass
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
