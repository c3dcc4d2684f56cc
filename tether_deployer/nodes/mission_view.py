"""`mission --foxglove PORT`: a mission watched live (nodes.live_view.LiveView) on its own DDS
domain. Importing this module does not import rclpy or foxglove (cli.py does on every mission);
a view does."""

from __future__ import annotations

import contextlib
import os

from .live_view import LiveView


@contextlib.contextmanager
def mission_view(port: int | None, kwargs: dict):
    """`mission --foxglove PORT`: a LiveView on the mission's DDS domain (chosen here as
    run_mission would: ROS_DOMAIN_ID if the user set it, else a free one put in
    kwargs['domain_id']) for the duration of the block; None
    (and nothing started) when port is None. ValueError (one line) if it cannot serve."""
    if port is None:
        yield None
        return
    from .runner import choose_domain, discovery_environment

    domain, source = choose_domain(kwargs.get("domain_id"))  # as run_mission chooses it
    os.environ.update(discovery_environment(source))
    if source == "picked":  # the mission on the view's domain; the user's stays theirs
        kwargs.update(domain_id=domain, domain_source=source)
    view = LiveView(port, domain_id=domain, announce=True,
                    ros2_control_controller_name=kwargs.get("ros2_control_controller_name", ""))
    try:
        yield view
    finally:
        view.close()

