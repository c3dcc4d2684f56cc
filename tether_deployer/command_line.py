"""The parser of every command line (cli.py, nodes/live_view.py): a bad argument is one line
and exit status EXIT_BAD_INPUT. Its own module, below cli.py and the nodes, so a node's own
command line (python -m tether_deployer.nodes.live_view) imports neither cli.py nor inputs.py."""

from __future__ import annotations

import argparse

EXIT_BAD_INPUT = 2  # every command's exit status for bad input


class OneLineParser(argparse.ArgumentParser):
    """argparse with a one-line error (and exit status EXIT_BAD_INPUT) instead of usage plus
    error."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")
