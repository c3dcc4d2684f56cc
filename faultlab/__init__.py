"""faultlab: the fault campaign of the node suite, test tooling outside the installed package.

    campaign  -- the scenarios (faults and attacks injected into real missions through the
                 ROS 2 nodes), their Rows and checks, and the table of docs/reliability.md
    relay     -- FaultRelayNode: tether/state passed on with drops, delays, duplicates,
                 reordering or NaN injected (in-process via mission_relay, or
                 `python -m faultlab.relay`)

Run from the repository root: `python -m faultlab --out docs/reliability.md [--only NAME ...]`.
The tests import it from there (pytest's `pythonpath = .` in setup.cfg). It is not installed
with tether_deployer (setup.py excludes it): a deployed reel has no use for a fault injector.
"""
