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
    holds short of the amplitude rule's 74.5 deg, lands within 5 km of the target (the
    amplitude rule: about 100 km; 2.8 km measured), and its prediction at the arming is within
    1 km of the flown landing (0.14 km measured: the libration of the full model's elastic
    tether, core.models.elastic_libration_acceleration; the rigid tether's was 5.2 km off, its
    crossing 0.65 s early) and of the flown release's time within 0.1 s."""
    cfg, summary, landing = landing_run
    assert summary["status"] == "released"
    assert summary["hold"]["amplitude_deg"] < 74.5
    guide = summary["guidance"]
    assert guide["rule"] == "landing" and guide["in_reach"] is True
    assert flown_miss_km(cfg, landing) < 5.0
    lat, lon = guide["predicted_landing_deg"]
    assert great_circle_m(lat, lon, landing["landing_latitude_deg"],
                          landing["landing_longitude_deg"]) < 1e3
    assert guide["predicted_release_time_s"] == pytest.approx(summary["release"]["time_s"],
                                                              abs=0.1)
    # the prediction from the release's own state: the flown miss (the same coast and descent)
    assert guide["predicted_at_release_km"] == pytest.approx(flown_miss_km(cfg, landing),
                                                             abs=1.0)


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


def short_landing(rate_hz: float = 1.0) -> MissionConfig:
    """A landing mission of one libration: config/landing.yaml from 60 deg; its target the
    landing of the amplitude rule at 61 deg (simulate: -40.810 N, -45.540 E, released at
    3,153 s) moved 20 km back along its track (reports.study_landing.track_point)."""
    return load_config(CONFIG / "landing.yaml").replace(
        control_rate_hz=rate_hz, initial_amplitude_deg=60.0, time_limit_orbits=1.0,
        target_latitude_deg=-40.945, target_longitude_deg=-45.694)


def test_the_sampled_loop_holds_where_simulate_does_and_lands_with_it():
    """At the nodes' 10 Hz the sampled loop (the reel's braking in its prediction, the rule
    evaluated again as its hold nears: Aim.revisit_s) holds within 0.5 s of simulate's event
    and lands within 1 km of simulate's landing, both within 3 km of the target (measured: 0.3 s
    and 0.1 km apart, 2.1 km); its guidance is simulate's (predicted at arming and at release:
    the flown miss within 1 km)."""
    cfg = short_landing(10.0)
    sampled, continuous = run_sampled_mission(cfg).summary(), simulate(cfg).summary()
    assert sampled["status"] == continuous["status"] == "released"
    assert sampled["hold"]["time_s"] == pytest.approx(continuous["hold"]["time_s"], abs=0.5)
    got, ref = (landing_summary(cfg, s["release"]) for s in (sampled, continuous))
    assert great_circle_m(got["landing_latitude_deg"], got["landing_longitude_deg"],
                          ref["landing_latitude_deg"], ref["landing_longitude_deg"]) < 1e3
    for summary, landing in ((sampled, got), (continuous, ref)):
        miss = flown_miss_km(cfg, landing)
        guide = summary["guidance"]
        assert miss < 3.0 and guide["in_reach"] is True
        assert guide["predicted_at_arm_km"] == pytest.approx(miss, abs=1.0)
        assert guide["predicted_at_release_km"] == pytest.approx(miss, abs=1.0)


def test_the_nodes_fly_the_landing_rule_as_the_sampled_loop_does():
    """The mission through the nodes (controller and release logic each with the rule, each
    fed by Aim.sample the tether's and the reel's state) is the sampled loop exactly
    (lockstep): the same hold, release and guidance, the guidance the release logic's (the
    rule that armed); released within a few km of the target."""
    from tether_deployer.nodes.runner import run_mission

    cfg = short_landing()
    got = run_mission(cfg)
    sampled = run_sampled_mission(cfg).summary()
    assert got["status"] == "released"
    assert {k: got[k] for k in sampled} == sampled
    # armed on the prediction: held and released far below the amplitude cap (80 deg)
    assert got["release"]["amplitude_deg"] < cfg.target_amplitude_deg - 10.0
    assert got["messages_by_topic"]["separation"] == 1
    guide = got["guidance"]
    assert guide["rule"] == "landing" and guide["in_reach"] is True
    assert guide["predicted_at_release_km"] == pytest.approx(
        flown_miss_km(cfg, landing_summary(cfg, got["release"])), abs=1.0)
    assert guide["predicted_at_release_km"] < 10.0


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
