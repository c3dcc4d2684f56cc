"""Shared fixtures: an isolated ROS 2 graph for single-node tests (real rclpy, no mocks)."""

import os
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.node import Node

from tether_deployer.nodes.runner import free_domain
from tether_deployer.nodes.runtime import make_executor
from tether_deployer.nodes.topics import DIAGNOSTICS_QOS

# mission and hil run on ROS_DOMAIN_ID when the user set it (nodes.runner.choose_domain): a
# shell that exports it would put every mission of the suite on one domain, shared with the
# user's own nodes. The suite's missions pick free domains; test_domain.py sets it per command.
os.environ.pop("ROS_DOMAIN_ID", None)


class Graph:
    """An isolated context (on a free DDS domain) + executor with a probe node, spun until a
    condition holds; collects /diagnostics."""

    def __init__(self):
        self.context = Context()
        rclpy.init(context=self.context, domain_id=free_domain())
        self.executor = make_executor("events", context=self.context)
        self.nodes = []
        self.probe = self.add(Node("probe", context=self.context))
        self.diagnostics = []
        self.probe.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append,
                                       DIAGNOSTICS_QOS)

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, predicate, timeout_s=10.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return predicate()

    def call(self, client, request, timeout_s=10.0):
        assert self.spin_until(lambda: client.service_is_ready(), timeout_s)
        future = client.call_async(request)
        assert self.spin_until(future.done, timeout_s)
        return future.result()

    def status(self, name):
        """The newest DiagnosticStatus of this name as (level, message, values dict)."""
        for array in reversed(self.diagnostics):
            for s in array.status:
                if s.name == name:
                    return s.level, s.message, {kv.key: kv.value for kv in s.values}
        return None

    def close(self):
        self.executor.shutdown()
        for node in self.nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def graph():
    g = Graph()
    yield g
    g.close()
