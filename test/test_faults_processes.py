"""Restarts: a node of the mission killed with SIGKILL mid-mission and restarted, as separate
processes (`python -m tether_deployer.nodes.<node>`), real DDS, real time sped up (x200), on a
random ROS_DOMAIN_ID in 100..200 with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST. The scenarios are
faultlab.campaign's (rows of docs/reliability.md)."""

import pytest

from faultlab import campaign


@pytest.mark.parametrize("scenario", campaign.PROCESSES, ids=lambda f: f.__name__)
def test_a_killed_node_restarts_and_the_mission_releases_once(scenario, tmp_path):
    row = scenario(tmp_path)
    print(f"{row.name}: {row.outcome} ({row.wall_s:.1f} s)")
    if not row.ok:  # every node's whole log, in the captured output (an assertion truncates)
        for log in sorted(tmp_path.glob("*.log")):
            print(f"--- {log.name}\n{log.read_text()}")
    assert row.ok, (row.failed(), row.outcome)
