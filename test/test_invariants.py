"""core.invariants: the plant's own state checked every step; an impossible one stops it."""

import math

import pytest

from tether_deployer.core.config import MissionConfig
from tether_deployer.core.invariants import LENGTH_MARGIN_M, LengthEnvelope, state_violation
from tether_deployer.core.reel import ReelLimits
from tether_deployer.flight.plant import STATUS_INVALID_STATE, PlantSimulator

LIMITS = ReelLimits(3.0, 0.05, 100.0, 60000.0)


def test_a_possible_state_passes_and_each_impossible_one_is_named():
    ok = (0.1, 0.2, 25000.0)
    assert state_violation(25000.0, 25000.0, ok, 100.0, 60000.0) is None
    assert state_violation(1.0, 100.0 - LENGTH_MARGIN_M, ok, 100.0, 60000.0) is None
    assert "not finite" in state_violation(25000.0, 25000.0, (0.1, math.nan), 100.0, 60000.0)
    assert "not finite" in state_violation(25000.0, 25000.0, (math.inf, -math.inf), 100.0,
                                           60000.0)
    assert "not finite" in state_violation(math.nan, 25000.0, ok, 100.0, 60000.0)
    assert "not positive" in state_violation(-1.0e6, 5000.0, ok, 100.0, 60000.0)
    assert "not positive" in state_violation(0.0, 5000.0, ok, 100.0, 60000.0)
    why = state_violation(25000.0, 60000.0 + 1.5 * LENGTH_MARGIN_M, ok, 100.0, 60000.0)
    assert "outside the reel's [100, 60000] m" in why
    assert "outside" in state_violation(25000.0, 99.0 - LENGTH_MARGIN_M, ok, 100.0, 60000.0)
    assert state_violation(25000.0, 60000.5, ok, 100.0, 60000.0, margin_m=0.1) is not None


def test_the_envelope_is_the_widest_the_limits_have_been():
    env = LengthEnvelope(LIMITS)
    env.update(ReelLimits(3.0, 0.05, 100.0, 20000.0))  # moved below the reel: it stays there
    assert (env.min_m, env.max_m) == (100.0, 60000.0)
    env.update(ReelLimits(3.0, 0.05, 50.0, 70000.0))
    assert (env.min_m, env.max_m) == (50.0, 70000.0)


def test_the_sampled_plant_stops_on_the_attacks_state_and_not_on_a_mission():
    """Issue 23: a reel length 20 km below the reel in one step (what two forged /joint_states
    samples did) drives the stretched length to -1e6 m; the plant now says so at that step."""
    cfg = MissionConfig(model="full", control_rate_hz=0.5)
    sim = PlantSimulator(cfg)
    for _ in range(10):
        sim.step(reel_motion=(sim.reel_length_m, 0.0))
    assert sim.violation is None
    sim.step(reel_motion=(sim.reel_length_m - 20000.5, 0.0))  # step 11: 5 km of reel
    sim.step(reel_motion=(sim.reel_length_m, 0.0))  # the capsule pulled through the mother
    assert sim.status == STATUS_INVALID_STATE
    assert sim.violation.startswith("step 12: tether length -") and "not positive" in (
        sim.violation)
    first = sim.violation
    sim.step()
    assert sim.violation == first  # the first one is kept


def test_a_nan_in_the_state_stops_the_sampled_plant():
    sim = PlantSimulator(MissionConfig(model="reduced", control_rate_hz=1.0))
    sim.step()
    sim.y[2] = math.nan  # a numerical blow-up
    sim.step()
    assert "not finite" in sim.violation and sim.status == STATUS_INVALID_STATE


@pytest.mark.parametrize("model", ["reduced", "full"])
def test_a_limit_moved_past_the_reel_is_no_violation(model):
    sim = PlantSimulator(MissionConfig(model=model, control_rate_hz=1.0))
    sim.reel.limits = ReelLimits(3.0, 0.05, 100.0, sim.reel_length_m - 5000.0)
    for _ in range(20):
        sim.command_rate(1.0)
        sim.step()
    assert sim.violation is None


def test_the_plant_node_stops_on_an_impossible_state_holds_the_reel_and_reports(graph):
    """A numerical blow-up (NaN in the integrated state) in the running plant node: it stops
    stepping at that step, publishes no state of it, holds the reel and reports ERROR."""
    from rclpy.parameter import Parameter

    from tether_deployer.nodes.diagnostics import ERROR
    from tether_deployer.nodes.plant import PlantNode

    plant = graph.add(PlantNode(context=graph.context, parameter_overrides=[
        Parameter(k, value=v) for k, v in {
            "time_mode": "realtime", "control_rate_hz": 10.0, "speedup": 20.0,
            "diagnostics_period_s": 0.2, "command_timeout_periods": 1.0e6}.items()]))
    assert graph.spin_until(lambda: plant.sim.step_index > 20)
    assert not plant.sim.reel.holding  # (no watchdog: it never holds for want of commands)
    published = plant.published["state"]
    plant.sim.y[2] = math.nan
    assert graph.spin_until(lambda: plant.finished)
    stopped_at = plant.sim.step_index
    assert plant.published["state"] <= published + 1  # (one step may have gone out before)
    assert graph.spin_until(lambda: (graph.status("plant: reel") or (0,))[0] == ERROR, 5.0)
    graph.spin_until(lambda: False, 0.5)
    assert plant.sim.step_index == stopped_at and plant.sim.reel.holding
    level, message, values = graph.status("plant: reel")
    assert "impossible state" in message and "not finite" in values["invalid_state"]
    assert plant.sim.status == STATUS_INVALID_STATE
