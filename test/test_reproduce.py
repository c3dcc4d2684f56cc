"""The paper reproduction (reports/reproduce.py): what its table says is what the runs give."""

import re

import pytest

from tether_deployer.flight.simulate import simulate
from tether_deployer.reports.reproduce import CONTROLLED, build_table, lambda_for_amplitude


@pytest.fixture(scope="module")
def table():
    runs = {"reduced": simulate(CONTROLLED, "reduced"),
            "full": simulate(CONTROLLED, "full", output_interval_s=1.0)}
    rows = {row["quantity"]: row for row in build_table(runs)}
    return rows, {model: run.summary() for model, run in runs.items()}


def _numbers(text):
    return [float(x) for x in re.findall(r"[-+]?\d+\.\d+|[-+]?\d+", text)]


def test_the_lambda_for_five_librations_is_run_with_the_hold_rule(table):
    """lambda* (abs(alpha) 74.5 deg at the 10th turning point, pumping on: 497 m) run as the
    mission runs: hold at 74.5 deg, release at the next rise through the vertical (released at
    74.50 deg after 4.43 orbits, length 24.70 to 25.88 km), not pumped past the fifth libration
    (which released at an estimated 86.2 deg, length 24.70 to 25.97 km)."""
    rows, _ = table
    lam = lambda_for_amplitude()
    star = simulate(CONTROLLED.replace(lambda_m=lam), "reduced").summary()
    assert star["release"]["amplitude_deg"] == pytest.approx(74.5, abs=0.05)
    note = rows["lambda giving 74.5 deg after 5 complete librations [m]"]["note"]
    assert f"{star['orbits']:.2f} orbits" in note
    assert f"released at {star['release']['amplitude_deg']:.2f} deg" in note
    length = rows[f"tether length range, lambda {lam:.0f} m [km]"]["project"]
    assert _numbers(length)[:2] == [round(star["length_min_m"] * 1e-3, 2),
                                    round(star["length_max_m"] * 1e-3, 2)]
    assert star["length_max_m"] < 25.9e3


def test_the_table_says_the_largest_angle_reached_is_below_the_estimate(table):
    """74.5 deg is the energy estimate at the hold; the swing's largest abs(alpha) is 67.9 deg."""
    rows, summaries = table
    row = rows["largest abs(alpha) reached, lambda 750 m [deg]"]
    largest = [max(abs(p["alpha_deg"]) for p in summaries[m]["turning_points"])
               for m in ("reduced", "full")]
    assert _numbers(row["project"]) == [round(x, 1) for x in largest]
    assert all(60.0 < x < 70.0 for x in largest)
    assert summaries["full"]["hold"]["amplitude_deg"] == pytest.approx(74.5, abs=1e-3)


def test_the_tension_and_slack_rows_are_the_integrators(table):
    """The full model's tension range and slack episodes in the table are simulate's summary
    (every LSODA step: 7.02 N, 9 episodes, 962 s in all, the longest 632 s, 225.8 m)."""
    rows, summaries = table
    full = summaries["full"]
    assert f"{full['tension_max_n']:.2f} (full)" in rows["tension [N]"]["project"]
    assert full["tension_max_n"] > 6.5
    slack = rows["slack (tension zero), lambda 750 m, full model"]["project"]
    s = full["slack"]
    assert _numbers(slack) == [s["episodes"], round(s["total_s"]), round(s["longest_s"]),
                               round(s["max_slack_m"], 1)]


def test_the_formula_and_the_two_body_perigee_are_compared_on_an_eccentric_orbit(table):
    """The paper's dh formula drops the radial velocity at release: on e = 0.02 it differs
    from the two-body perigee by kilometres (8.2 km reduced, 26.2 km full), and the table
    says so with both numbers."""
    rows, _ = table
    row = rows["dh, formula against two-body, e = 0.02 [km]"]
    for model in ("reduced", "full"):
        r = simulate(CONTROLLED.replace(eccentricity=0.02), model).summary()["release"]
        difference = (r["delta_h_m"] - r["delta_h_two_body_m"]) * 1e-3
        assert abs(difference) > 1.0
        assert f"({difference:+.1f}) ({model})" in row["project"]
