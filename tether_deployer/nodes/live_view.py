"""A live view of the suite's topics in Foxglove, without foxglove_bridge (no wheel has it).

LiveView serves the topics over the Foxglove WebSocket protocol with the Foxglove SDK
(foxglove-sdk, `import foxglove`): `foxglove.start_server(host, port)` and one foxglove Channel
per topic, with message encoding "cdr" and the ROS 2 message definition as schema (encoding
"ros2msg", the concatenated definition rosbag2 embeds, from bag.types.definition: the bag
writer's schemas, so a live view and a bag look the same to Foxglove). The topics are the
recorder's (nodes.recorder.suite_topics: the one table of the suite's topics and their types),
plus any `extra_topics` (hil adds the reel driver's /joint_states).

Each message is forwarded as it arrived (raw CDR bytes, never decoded): subscriptions in a node
that no executor spins, taken in bulk every DRAIN_PERIOD_S by a thread of their own, as the
recorder takes its (a callback per message would cost the mission's loop more). A topic is
subscribed only while a client subscribes to its channel (the thread looks each drain; /clock,
the time, always): every reader costs the process a delivery per message (measured in
docs/hil.md, "Foxglove"), so a view nobody watches costs next to nothing, and one watching a
panel or two pays only for their topics. They are BEST_EFFORT (a viewer must not add the
acknowledgements and resends of a reliable reader to the loop's publishers; a late sample is
dropped, as Foxglove drops a slow client's backlog) except for a TRANSIENT_LOCAL topic (the
Separation), kept RELIABLE + TRANSIENT_LOCAL so that a view started late still gets it.

Log time (the messageData timestamp Foxglove plots against): the message's own header stamp,
which is the simulated time on the plant's, controller's and release logic's topics (and /clock);
for a topic without a stamp, or stamped by the node's clock (/diagnostics: wall time), the
newest simulated time seen. The server has the Time capability and broadcasts that time, so
Foxglove's clock follows the mission.

The server listens on 127.0.0.1 by default (loopback only: nothing outside the host can
connect); port 0 picks a free port (LiveView.port has it). A port in use is a ValueError of one
line. The SDK speaks the subprotocol `foxglove.sdk.v1` (the same protocol as
`foxglove.websocket.v1`, renamed in foxglove_bridge 3 / the SDK); Foxglove opens it with "Open
connection" > "Foxglove WebSocket" > ws://127.0.0.1:PORT (docs/hil.md, "Foxglove").

Standalone, for any running graph (e.g. `ros2 launch`), on ROS_DOMAIN_ID:
    python -m tether_deployer.nodes.live_view [PORT] [--host HOST]
Importing this module does not import rclpy or foxglove (cli.py builds its parser from it);
creating a LiveView does.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import struct
import sys
import threading

DEFAULT_HOST = "127.0.0.1"  # loopback only
DEFAULT_PORT = 8765  # Foxglove's (and foxglove_bridge's) default
DRAIN_PERIOD_S = 0.02  # wall
VIEW_DEPTH = 1000  # per topic: what may wait between two drains (a fast lockstep mission)
SERVER_NAME = "tether_deployer"
# Topics stamped by the publishing node's clock (nodes.diagnostics: wall time), not with the
# simulated time of a sample: logged at the newest simulated time instead.
NODE_CLOCK_TOPICS = ("/diagnostics",)
_STAMP = {True: struct.Struct("<iI"), False: struct.Struct(">iI")}  # sec, nanosec
_STAMPED_FIRST_FIELDS = ("std_msgs/Header", "builtin_interfaces/Time")


def parse_port(text: str) -> int:
    """--foxglove's PORT: an integer 0..65535 (0: any free port). argparse type."""
    try:
        port = int(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected a TCP port 0..65535 (0: any free one), "
                                         f"got {text!r}") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"expected a TCP port 0..65535 (0: any free one), "
                                         f"got {port}")
    return port


def add_argument(parser) -> None:
    """--foxglove [PORT] on a command's parser (mission, hil)."""
    parser.add_argument("--foxglove", nargs="?", const=DEFAULT_PORT, type=parse_port,
                        metavar="PORT", help=f"serve the topics live to Foxglove on "
                        f"ws://{DEFAULT_HOST}:PORT (default {DEFAULT_PORT}; 0: a free port, "
                        f"in the summary); docs/hil.md, 'Foxglove'")


def stamp_ns(data: bytes) -> int | None:
    """The stamp (ns) of a CDR message whose first field is a std_msgs/Header or a
    builtin_interfaces/Time (both begin with int32 sec, uint32 nanosec right after the
    4-byte encapsulation header); None if the bytes are too short to hold one."""
    if len(data) < 12:
        return None
    sec, nanosec = _STAMP[bool(data[1] & 1)].unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


class LiveView:
    """The Foxglove server and the subscriptions; see the module docstring.

    port: TCP port (0: a free one). domain_id: the DDS domain (None: ROS_DOMAIN_ID).
    ros2_control_controller_name: also /<name>/commands. extra_topics: more (topic, message
    class, type name) to serve. announce: print the URL on stderr once serving.
    received: messages taken per topic (while watched; /clock always); logged: those
    forwarded to a client.
    """

    def __init__(self, port: int = DEFAULT_PORT, *, host: str = DEFAULT_HOST,
                 domain_id: int | None = None, ros2_control_controller_name: str = "",
                 extra_topics=(), announce: bool = False):
        import foxglove

        self.host = host
        self.context = None
        self._thread = None
        self.fox = foxglove.Context()
        try:
            self.server = foxglove.start_server(
                name=SERVER_NAME, host=host, port=port, context=self.fox,
                capabilities=[foxglove.Capability.Time])
        except (RuntimeError, OverflowError, TypeError) as exc:
            why = " ".join(str(exc).split()).removeprefix("FoxgloveError: ")
            raise ValueError(f"--foxglove {port}: cannot serve on {host}:{port} ({why})") \
                from None
        self.port = self.server.port
        try:
            self._start_ros(domain_id, ros2_control_controller_name, extra_topics)
        except BaseException:
            self.close()
            raise
        if announce:
            print(f"tether-deployer: live view on {self.url} (Foxglove: Open connection > "
                  f"Foxglove WebSocket)", file=sys.stderr, flush=True)

    def _start_ros(self, domain_id, controller_name: str, extra_topics) -> None:
        import foxglove
        import rclpy
        from rclpy.context import Context
        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from ..bag.types import definition
        from ..bag.writer import MESSAGE_ENCODING, SCHEMA_ENCODING
        from .record_topics import suite_topics
        from .topics import CLOCK_TOPIC, LOCKSTEP

        topics = [(name, cls, type_name, offered.get("durability") == "transient_local")
                  for name, cls, type_name, offered in suite_topics(LOCKSTEP, controller_name)]
        topics += [(name, cls, type_name, False) for name, cls, type_name in extra_topics]
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node("live_view", context=self.context)
        self.received: dict[str, int] = {}
        self.logged = 0
        self.sim_ns = 0  # the newest simulated time seen
        self._topics: list[_Topic] = []
        schemas = {}
        for name, cls, type_name, transient in topics:
            name = self.node.resolve_topic_name(name)
            if type_name not in schemas:
                schemas[type_name] = foxglove.Schema(
                    name=type_name, encoding=SCHEMA_ENCODING,
                    data=definition(type_name)[0].encode())
            channel = foxglove.Channel(name, schema=schemas[type_name],
                                       message_encoding=MESSAGE_ENCODING, context=self.fox)
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST, depth=1 if transient else VIEW_DEPTH,
                reliability=(ReliabilityPolicy.RELIABLE if transient
                             else ReliabilityPolicy.BEST_EFFORT),
                durability=(DurabilityPolicy.TRANSIENT_LOCAL if transient
                            else DurabilityPolicy.VOLATILE))
            first = next(iter(cls.get_fields_and_field_types().values()), "")
            self._topics.append(_Topic(
                name, cls, qos, channel,
                stamped=first in _STAMPED_FIRST_FIELDS and name not in NODE_CLOCK_TOPICS,
                always=name == CLOCK_TOPIC))
            self.received[name] = 0
        self._stop = threading.Event()
        self.error: str | None = None
        self._thread = threading.Thread(target=self._run, name="live_view", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def _run(self) -> None:
        try:
            while not self._stop.wait(DRAIN_PERIOD_S):
                self.drain()
        except Exception as exc:  # noqa: BLE001 - the view stops; the mission goes on
            self.error = " ".join(str(exc).split()) or type(exc).__name__
            print(f"tether-deployer: live view stopped: {self.error}", file=sys.stderr)

    def drain(self) -> int:
        """Subscribe to what a client now watches, unsubscribe from what none does; forward
        every message waiting; returns how many were taken."""
        n = 0
        sim_ns = self.sim_ns
        for topic in self._topics:
            watched = topic.channel.has_sinks()
            if topic.sub is None:
                if not (watched or topic.always):
                    continue
                topic.sub = self.node.create_subscription(topic.cls, topic.name, _unused,
                                                          topic.qos, raw=True)
            elif not (watched or topic.always):
                self.node.destroy_subscription(topic.sub)
                topic.sub = None
                continue
            sub = topic.sub
            take = sub.handle.take_message
            msg_type = sub.msg_type
            stamped = topic.stamped
            got_here = 0
            with sub.handle:
                if watched:  # forward each message
                    log = topic.channel.log
                    while (got := take(msg_type, True)) is not None:
                        got_here += 1
                        t = stamp_ns(got[0]) if stamped else None
                        if t is None:
                            t = sim_ns
                        elif t > sim_ns:
                            sim_ns = t
                        log(got[0], log_time=t)
                    self.logged += got_here
                else:  # /clock, unwatched: only the newest stamp (the time)
                    last = None
                    while (got := take(msg_type, True)) is not None:
                        got_here += 1
                        last = got
                    t = stamp_ns(last[0]) if stamped and last is not None else None
                    if t is not None and t > sim_ns:
                        sim_ns = t
            self.received[topic.name] += got_here
            n += got_here
        if sim_ns != self.sim_ns:
            self.sim_ns = sim_ns
            self.server.broadcast_time(sim_ns)
        return n

    def summary(self) -> dict:
        """What the mission's --json summary reports: where it served and what."""
        return {"url": self.url, "host": self.host, "port": self.port,
                "received": {k: v for k, v in self.received.items() if v},
                "logged": self.logged, "error": self.error}

    def close(self) -> None:
        """Stop the drain thread, the subscriptions and the server (idempotent)."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
            self._thread = None
        if self.context is not None:
            import rclpy

            if getattr(self, "node", None) is not None:
                self.node.destroy_node()
            rclpy.try_shutdown(context=self.context)
            self.context = None
        if self.server is not None:
            self.server.stop()
            self.server = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


class _Topic:
    """One served topic: its channel, and its subscription while a client watches it (always
    for /clock, the time)."""

    __slots__ = ("name", "cls", "qos", "channel", "stamped", "always", "sub")

    def __init__(self, name, cls, qos, channel, *, stamped: bool, always: bool):
        self.name, self.cls, self.qos, self.channel = name, cls, qos, channel
        self.stamped, self.always = stamped, always
        self.sub = None


def joint_state_topics() -> list[tuple]:
    """The reel joint (/joint_states, sensor_msgs/JointState: the reel driver's, or a real
    reel's joint_state_broadcaster), as extra_topics: hil serves it beside the suite's."""
    from sensor_msgs.msg import JointState

    from .joint_states import JOINT_STATES_TOPIC

    return [(JOINT_STATES_TOPIC, JointState, "sensor_msgs/msg/JointState")]


def _unused(_msg) -> None:
    """The subscriptions' callback, never called: no executor spins their node."""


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


def main(argv: list[str] | None = None) -> int:
    """Serve the suite's topics on ROS_DOMAIN_ID until Ctrl-C / SIGTERM."""
    import signal

    from ..command_line import OneLineParser  # a bad argument is one line, exit 2

    parser = OneLineParser(prog="python -m tether_deployer.nodes.live_view",
                     description=__doc__.splitlines()[0])
    parser.add_argument("port", nargs="?", type=parse_port, default=DEFAULT_PORT)
    parser.add_argument("--host", default=DEFAULT_HOST,
                        help=f"address to listen on (default {DEFAULT_HOST}: this host only)")
    parser.add_argument("--ros2-control-controller-name", default="",
                        help="also serve /<name>/commands")
    args = parser.parse_args(argv)
    try:
        view = LiveView(args.port, host=args.host, announce=True,
                        ros2_control_controller_name=args.ros2_control_controller_name,
                        extra_topics=joint_state_topics())
    except ValueError as exc:
        print(f"tether-deployer: error: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        view.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
