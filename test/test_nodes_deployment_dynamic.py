"""test_nodes_deployment's whole-mission tests on the dynamic (brake-driven) deployment: its
own file, so that pytest-xdist's loadfile flies it on one worker while the static one (in
test_nodes_deployment.py) flies on the other."""

import pytest
from test_nodes_deployment import (  # noqa: F401 (collected here, on this file's fixture)
    fly_recorded,
    test_mission_runs_end_to_end_and_agrees_with_the_core,
    test_the_bag_shows_the_phases_and_a_hand_over_without_a_jump,
)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    return fly_recorded("dynamic", tmp_path_factory)
