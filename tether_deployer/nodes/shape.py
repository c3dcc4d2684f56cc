"""The tether's shape as a visualization_msgs/Marker line strip on `tether/shape`, for viewers.

The points go from the mother satellite (the origin of the `orbital` frame) to the capsule, in
metres: the nodes of the beads model (core.beads), or the straight line of the other models
(flight.plant.PlantSimulator.tether_shape_m). RViz and Foxglove draw it as it is; the line width
is a fixed 20 m, about what shows at the 25-30 km scale of the mission.
"""

from __future__ import annotations

from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker

from .topics import ORBITAL_FRAME

LINE_WIDTH_M = 20.0


def tether_marker() -> Marker:
    """An empty tether line strip (namespace 'tether', id 0) in the orbital frame."""
    m = Marker()
    m.header.frame_id = ORBITAL_FRAME
    m.ns, m.id, m.type, m.action = "tether", 0, Marker.LINE_STRIP, Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x = LINE_WIDTH_M
    m.color.r, m.color.g, m.color.b, m.color.a = 1.0, 0.8, 0.2, 1.0
    return m


def set_tether_marker(m: Marker, stamp, points_m) -> None:
    """Stamp the strip and set its points [m] (x, y, z tuples); None: delete it (no tether)."""
    m.header.stamp = stamp
    if points_m is None:
        m.action = Marker.DELETE
        m.points = []
        return
    m.action = Marker.ADD
    m.points = [Point(x=x, y=y, z=z) for x, y, z in points_m]
