"""release_rule landing on arrays (issue 22): flight.batch flies mission.outcome's rule
(landing_margin on landing_ahead_batch's predictions), bound to simulate's; the late-libration
fallback; the release's own errors as dispersions; the footprint about the target."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tether_deployer.core.config import load as load_config
from tether_deployer.core.descent import Release, deliver, landing_summary
from tether_deployer.core.prediction import crossings_ahead, crossings_batch
from tether_deployer.flight.batch import simulate_batch
from tether_deployer.flight.simulate import simulate
from tether_deployer.mission.outcome import flown_miss_km, great_circle_m, landing_margin

CONFIG = Path(__file__).resolve().parents[1] / "config"
#: initial amplitudes of config/landing.yaml: 40 deg holds on the along-track miss's zero; 39 deg
#: never reaches it in its window (before the fallback it pumped on to the 80 deg cap and
#: released a libration late, 4,809 km from the target)
AMPLITUDES = (40.0, 39.0)


@pytest.fixture(scope="module")
def landing_cfg():
    return load_config(CONFIG / "landing.yaml").replace(model="reduced")


@pytest.fixture(scope="module")
def flown(landing_cfg):
    """simulate (reduced) and the batch on the same configs, with their landings."""
    cfgs = [landing_cfg.replace(initial_amplitude_deg=a) for a in AMPLITUDES]
    single = [simulate(c).summary() for c in cfgs]
    batch = simulate_batch(cfgs, workers=1)
    releases = [Release.of(c, batch.release_time_s[k], batch.release_theta_rad[k],
                           batch.release_alpha_rad[k], batch.release_alpha_rate_rad_s[k],
                           batch.release_length_m[k], batch.release_length_rate_mps[k])
                for k, c in enumerate(cfgs)]
    landed = deliver(cfgs, releases)
    return cfgs, single, batch, landed


def test_crossings_batch_is_crossings_ahead_on_arrays(landing_cfg):
    """The batch's prediction of the crossings ahead is the rule's own (crossings_ahead), state
    by state on seeded states with and without a braking reel (some crossing while it brakes):
    the same crossings to 1e-9 s, rad, rad/s."""
    o = landing_cfg.orbit
    rng = np.random.default_rng(7)
    n = 40
    theta, alpha = rng.uniform(0.0, 6.0, n), rng.uniform(-1.2, 1.2, n)
    rate, length = rng.uniform(-1e-3, 1e-3, n), rng.uniform(2e4, 3e4, n)
    reel = rng.uniform(-3.0, 3.0, n)
    reel[:10] = 0.0
    alpha[10:15], rate[10:15], reel[10:15] = -0.01, 8e-4, 2.5  # crossing while it brakes
    horizon = 2.0 * o.period_s
    dt, th, ad, _rest = crossings_batch(
        np.full(n, o.eccentricity), np.full(n, o.semi_latus_rectum_m),
        np.full(n, o.angular_momentum_m2_s), o.mu_m3_s2, theta, alpha, rate, length, reel,
        np.full(n, 0.05), np.full(n, horizon), 4)
    listed = 0
    for i in range(n):
        brake = (reel[i], 0.05) if reel[i] else None
        got = crossings_ahead(o, theta[i], alpha[i], rate[i], length[i], horizon, 4, brake)
        assert np.count_nonzero(np.isfinite(dt[:, i])) == len(got)
        for k, (t_k, th_k, ad_k) in enumerate(got):
            assert abs(dt[k, i] - t_k) < 1e-9 and abs(th[k, i] - th_k) < 1e-9
            assert abs(ad[k, i] - ad_k) < 1e-12
        listed += len(got)
    assert listed > 60


def test_the_batch_flies_the_landing_rule_as_simulate_does(flown):
    """The batch (120 s steps, the margin at each) and simulate (continuous, the rule's 10 s
    verdicts with its sensitivity in between) release at the same crossing (within 30 s, a
    libration is ~3,300 s) after as many librations; the landings: within 30 km where the rule
    holds on the along-track miss's zero (40 deg), within 250 km on the late window's fallback
    (39 deg: the miss there rises ~1 km/s with the hold's time)."""
    cfgs, single, batch, landed = flown
    for k, tolerance_m in enumerate((30e3, 250e3)):
        assert batch.status[k] == single[k]["status"] == "released"
        assert batch.release_time_s[k] == pytest.approx(single[k]["release"]["time_s"],
                                                        abs=30.0)
        assert batch.librations[k] == single[k]["librations"]
        ref = landing_summary(cfgs[k], single[k]["release"])
        gap = great_circle_m(landed["landing_latitude_deg"][k],
                             landed["landing_longitude_deg"][k], ref["landing_latitude_deg"],
                             ref["landing_longitude_deg"])
        assert gap < tolerance_m


def test_a_window_that_misses_the_zero_is_taken_at_its_nearest(flown):
    """Issue 22's late librations: at 39 deg the along-track miss of the third libration's
    crossing never reaches zero. The rule takes that crossing at its nearest (the fallback of
    landing_margin) instead of pumping on to the cap: released after 3 librations, within
    1,500 km (before: the cap, 4 librations, 4,809 km), in simulate and in the batch."""
    cfgs, single, batch, landed = flown
    assert single[1]["librations"] == 3 and batch.librations[1] == 3
    assert single[1]["hold"]["amplitude_deg"] < 70.0  # not the 80 deg cap
    assert flown_miss_km(cfgs[1], landing_summary(cfgs[1], single[1]["release"])) < 1500.0
    miss = great_circle_m(landed["landing_latitude_deg"][1], landed["landing_longitude_deg"][1],
                          cfgs[1].target_latitude_deg, cfgs[1].target_longitude_deg)
    assert miss < 1500e3


def test_landing_margin_is_one_rule_on_floats_and_arrays():
    """landing_margin on arrays is landing_margin on each float; the fallback needs the landing
    on the target's track line and the least miss beyond reach but within 2,000 km."""
    along = np.array([-50e3, 50e3, 900e3, 900e3, 900e3, np.nan, 3000e3])
    miss = np.array([60e3, 60e3, 1000e3, 1000e3, 1000e3, np.inf, 3100e3])
    sign = np.array([1.0, -1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
    least = np.array([60e3, 60e3, 900e3, 990e3, 90e3, np.inf, 2500e3])
    track = np.array([30e3, 30e3, 30e3, 30e3, 30e3, 30e3, 30e3])
    got = landing_margin(along, miss, sign, least, 100e3, track)
    each = [landing_margin(*(float(v[i]) for v in (along, miss, sign, least)), 100e3,
                           float(track[i])) for i in range(along.size)]
    assert got.tolist() == each
    assert got[0] > 0.0 and got[1] > 0.0  # through zero, either way
    assert got[2] > 0.0 and got[3] < 0.0  # risen 100 km above its least: held; 10 km: not
    assert got[4] < 0.0 and got[5] == -1.0 and got[6] < 0.0  # least within reach; no landing


def test_a_release_error_out_of_its_range_is_refused_in_one_line(tmp_path, capsys):
    """montecarlo.dispersions' CUT_KEYS (no MissionConfig key): a bound outside the key's range
    is refused before any work, one line naming the key (exit 2)."""
    from tether_deployer import cli

    bad = tmp_path / "d.yaml"
    bad.write_text("parameters:\n  release_delay_s: {distribution: uniform, low: 0.0, "
                   "high: 20.0}\n")
    code = cli.main(["montecarlo", "--config", str(CONFIG / "landing.yaml"), "--dispersions",
                     str(bad), "--samples", "4", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "parameters.release_delay_s: high: release_delay_s: must be in [0, 10]" in err
    assert not (tmp_path / "o").exists()


def test_a_release_delay_moves_the_cut_along_the_libration(landing_cfg):
    """Release.delayed: the cut d later is the libration d further (alpha by alpha_dot d to
    first order), and back again with -d."""
    rel = Release.of(landing_cfg, 15000.0, 12.5, 0.0, 9e-4, 25000.0, 0.0)
    later = rel.delayed(0.2)
    assert later.time_s == pytest.approx(15000.2, abs=1e-9)
    assert later.alpha_rad == pytest.approx(9e-4 * 0.2, rel=1e-6)
    back = later.delayed(-0.2)
    assert back.alpha_rad == pytest.approx(0.0, abs=1e-9)
    assert back.alpha_rate_rad_s == pytest.approx(9e-4, rel=1e-6)


def test_the_guided_footprint_beats_the_amplitude_rule_and_keeps_above_the_floor():
    """A small seeded Monte Carlo (config/landing.yaml, the same chunks as montecarlo without
    Dask): the guided rule's median miss is below the amplitude rule's (the default mission's
    74.5 deg hold), and the descent-only run (the same guided release, only mass, Cd, density
    dispersed) is at or below the guided one."""
    from tether_deployer.core.config import read_document
    from tether_deployer.montecarlo import dispersions as disp
    from tether_deployer.montecarlo.engine import run_in_process
    from tether_deployer.montecarlo.summary import about_target, numpy_columns

    cfg = load_config(CONFIG / "landing.yaml").replace(model="reduced")
    n = 120

    def p50(cfg, path):
        spec = disp.parse(read_document(CONFIG / path, "d"), cfg.as_dict(), path)
        cols = numpy_columns(run_in_process(cfg.as_dict(), spec, n, seed=3, chunk=n))
        got = about_target(cols["landing_latitude_deg"], cols["landing_longitude_deg"],
                           cfg.target_latitude_deg, cfg.target_longitude_deg, 100.0, n)
        return got["miss_p50_km"]

    guided = p50(cfg, "dispersions_release.yaml")
    amplitude = p50(cfg.replace(release_rule="amplitude", target_amplitude_deg=74.5),
                    "dispersions_release.yaml")
    floor = p50(cfg, "dispersions_descent.yaml")
    assert math.isfinite(guided) and guided < amplitude
    assert floor <= guided
