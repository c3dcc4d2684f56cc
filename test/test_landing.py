"""release_rule landing (mission.outcome.LandingRule): the rule that aims at a ground point."""

from __future__ import annotations

from pathlib import Path

import pytest

from tether_deployer.core.config import MissionConfig
from tether_deployer.core.config import load as load_config
from tether_deployer.core.descent import landing_summary, release_of_record
from tether_deployer.flight.batch import simulate_batch
from tether_deployer.flight.plant import run_sampled_mission
from tether_deployer.flight.simulate import simulate
from tether_deployer.mission.outcome import LandingRule, flown_miss_km, great_circle_m

CONFIG = Path(__file__).resolve().parents[1] / "config"


@pytest.fixture(scope="module")
def landing_run():
    cfg = load_config(CONFIG / "landing.yaml")
    summary = simulate(cfg).summary()
    return cfg, summary, landing_summary(cfg, summary["release"])


def test_landing_rule_lands_near_the_target_and_predicts_its_landing(landing_run):
    """config/landing.yaml (the default landing moved 100 km back along the track): the rule
    holds short of the amplitude rule's 74.5 deg, lands within 30 km of the target (the
    amplitude rule: about 100 km), and its prediction at the arming is within 10 km of the
    flown landing (the full model against the rule's reduced libration)."""
    cfg, summary, landing = landing_run
    assert summary["status"] == "released"
    assert summary["hold"]["amplitude_deg"] < 74.5
    guide = summary["guidance"]
    assert guide["rule"] == "landing" and guide["in_reach"] is True
    assert flown_miss_km(cfg, landing) < 30.0
    lat, lon = guide["predicted_landing_deg"]
    assert great_circle_m(lat, lon, landing["landing_latitude_deg"],
                          landing["landing_longitude_deg"]) < 10e3
    assert guide["predicted_release_time_s"] == pytest.approx(summary["release"]["time_s"],
                                                              abs=2.0)


def test_landing_rule_prediction_at_release_is_the_flown_landing(landing_run):
    """The rule's own coast and descent (descend_batch, steps x4) from the flown release: within
    1 km of the flown landing (the same model: core.descent.deliver at its own steps)."""
    cfg, summary, landing = landing_run
    rule = LandingRule.from_config(cfg)
    got = rule.landings_of([release_of_record(cfg, summary["release"])])
    assert great_circle_m(got["lat"][0], got["lon"][0], landing["landing_latitude_deg"],
                          landing["landing_longitude_deg"]) < 1e3


def test_a_target_out_of_reach_is_reported_so():
    """A target on the far side of the Earth from every landing the mission can give: not in
    reach before the mission nor at the arming, the predicted miss thousands of km."""
    cfg = MissionConfig(release_rule="landing", target_latitude_deg=-19.4,
                        target_longitude_deg=121.5, time_limit_orbits=4.0)
    summary = simulate(cfg).summary()
    guide = summary["guidance"]
    assert guide["in_reach"] is False
    assert guide["predicted_before_km"] > 1000.0
    assert guide["predicted_at_arm_km"] is None or guide["predicted_at_arm_km"] > 1000.0


def test_the_sampled_loop_flies_the_landing_rule():
    """run_sampled_mission (the nodes' loop without ROS) builds the same rule object: it holds
    and releases at the crossing simulate releases at and lands within 100 km of the target."""
    cfg = load_config(CONFIG / "landing.yaml").replace(control_rate_hz=1.0)
    sampled = run_sampled_mission(cfg).summary()
    continuous = simulate(cfg).summary()
    assert sampled["status"] == "released"
    assert sampled["release"]["time_s"] == pytest.approx(continuous["release"]["time_s"],
                                                         abs=30.0)
    assert flown_miss_km(cfg, landing_summary(cfg, sampled["release"])) < 100.0


def test_the_batch_refuses_the_perigee_rule():
    """The batch integrator flies the amplitude and landing rules: the perigee rule it refuses
    (one line) instead of flying another in its place."""
    with pytest.raises(ValueError, match="release_rule: mission 0 has 'perigee'"):
        simulate_batch([MissionConfig(release_rule="perigee")])


def test_montecarlo_refuses_the_perigee_rule_on_the_batch_in_one_line(tmp_path, capsys):
    """montecarlo --model reduced (the batch) with release_rule perigee: one line, exit 2,
    nothing made (the amplitude rule is never flown in its place)."""
    from tether_deployer import cli

    out = tmp_path / "o"
    code = cli.main(["montecarlo", "--config", str(CONFIG / "landing.yaml"), "--dispersions",
                     str(CONFIG / "dispersions.yaml"), "--samples", "4", "--out", str(out),
                     "--set", "release_rule=perigee"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "release_rule: 'perigee' needs --model full" in err
    assert not out.exists()
