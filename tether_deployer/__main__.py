"""Run the command line interface: ``python -m tether_deployer ...``."""

import sys

from tether_deployer.cli import main

if __name__ == "__main__":
    sys.exit(main())
