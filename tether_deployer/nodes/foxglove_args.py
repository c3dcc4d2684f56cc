"""The command lines' --foxglove [PORT] (mission, hil, python -m tether_deployer.nodes.live_view):
the port's parsing and the live view's default address. Imports neither rclpy nor foxglove
(cli.py builds its parser from it)."""

from __future__ import annotations

import argparse

DEFAULT_HOST = "127.0.0.1"  # loopback only
DEFAULT_PORT = 8765  # Foxglove's (and foxglove_bridge's) default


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
