"""A live view of the suite's topics in Foxglove, without foxglove_bridge (no wheel has it).

LiveView serves the topics over the Foxglove WebSocket protocol with the Foxglove SDK
(foxglove-sdk, `import foxglove`): `foxglove.start_server(host, port)` and one foxglove Channel
per topic, with message encoding "cdr" and the ROS 2 message definition as schema (encoding
"ros2msg", the concatenated definition rosbag2 embeds, from bag.types.definition: the bag
writer's schemas, so a live view and a bag look the same to Foxglove). The topics are the
recorder's (nodes.record_topics.suite_topics: the one table of the suite's topics and their
types), plus any `extra_topics` (hil adds the reel driver's /joint_states): nodes.view_topics.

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
Importing this module does not import rclpy or foxglove (nodes.mission_view, which cli.py imports
on every mission, imports it); creating a LiveView does. --foxglove's parsing:
nodes.foxglove_args; the stamps read from the bytes: nodes.cdr_stamp.
"""

from __future__ import annotations

import sys
import threading

from .cdr_stamp import stamp_ns
from .foxglove_args import DEFAULT_HOST, DEFAULT_PORT, parse_port
from .view_topics import joint_state_topics, view_topics

DRAIN_PERIOD_S = 0.02  # wall
SERVER_NAME = "tether_deployer"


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
        import rclpy
        from rclpy.context import Context
        from rclpy.node import Node

        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node("live_view", context=self.context)
        self.logged = 0
        self.sim_ns = 0  # the newest simulated time seen
        self._topics = view_topics(self.node, self.fox, controller_name, extra_topics)
        self.received: dict[str, int] = {topic.name: 0 for topic in self._topics}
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


def _unused(_msg) -> None:
    """The subscriptions' callback, never called: no executor spins their node."""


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
