"""The coast from the release to the entry interface in the mother's own field (core.coast,
core.gravity; issue 22): bound to the conic where they must agree (no J2), checked against an
independent integration (Cartesian RK45, its own J2 from the potential), the planar mother at
62.9 deg against a 3-D integration, and the default mission's figures at exact_j2 against the
outside integration the issue gives (dh -340.1 km, entry 1,123.0 s / -1.355 deg)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tether_deployer.core.coast import coast_to_interface, release_outcome_in_field
from tether_deployer.core.config import MissionConfig
from tether_deployer.core.entry import entry_interface
from tether_deployer.core.fidelity import dynamics_for
from tether_deployer.core.gravity import GravityField, OrbitPlane, orbit_frame
from tether_deployer.core.perigee import free_libration_release

MU = 3.986004418e14
RE = 6378137.0
J2 = 1.08262668e-3
R_EI = RE + 120e3


def _release(amplitude_deg=75.0, length_m=25_600.0):
    """The default mission's release: 25.6 km at 75 deg, at the vertical, circular 6,645 km."""
    out = free_libration_release(length_m, math.radians(amplitude_deg), 6_645_000.0)
    return np.array(out.position_m), np.array(out.velocity_mps)


def _placed(pos, vel, u_deg, inclination_deg=62.9):
    radial, along = orbit_frame(math.radians(inclination_deg), 0.3, math.radians(u_deg))
    return pos[0] * radial + pos[1] * along, vel[0] * radial + vel[1] * along


@pytest.mark.parametrize("amplitude_deg", [60.0, 75.0, 85.0])
def test_point_mass_coast_is_the_conic(amplitude_deg):
    """J2 = 0: the integrated coast (its interface and perigee events) equals core.entry's
    closed form and core.perigee's two-body perigee: the two-body case's formulas are the
    integrated field's limit (time 1 ms, angle 1e-8 rad, speed 1 mm/s, perigee 1 m)."""
    pos, vel = _release(amplitude_deg)
    conic = entry_interface(pos, vel)
    coast = coast_to_interface(*_placed(pos, vel, 280.0), GravityField(MU, 0.0))
    assert coast.reaches and conic is not None
    assert coast.time_from_release_s == pytest.approx(conic.time_from_release_s, abs=1e-3)
    assert coast.flight_path_angle_rad == pytest.approx(conic.flight_path_angle_rad, abs=1e-8)
    assert coast.speed_mps == pytest.approx(conic.speed_mps, abs=1e-3)
    assert coast.range_angle_rad == pytest.approx(conic.range_angle_rad, abs=1e-8)
    assert coast.true_anomaly_rad == pytest.approx(conic.true_anomaly_rad, abs=1e-8)
    two_body = free_libration_release(25_600.0, math.radians(amplitude_deg), 6_645_000.0)
    assert coast.perigee_radius_m == pytest.approx(two_body.perigee_radius_m, abs=1.0)


def test_a_release_that_stays_up_has_its_perigee_and_no_entry():
    """A short tether at rest: the perigee (first minimum radius) above the interface, no
    entry, and the conic says the same."""
    pos, vel = _release(0.0, 5_000.0)
    coast = coast_to_interface(*_placed(pos, vel, 0.0), GravityField(MU, J2))
    assert not coast.reaches and math.isnan(coast.time_from_release_s)
    assert coast.perigee_radius_m > R_EI
    assert entry_interface(pos, vel) is None


def _independent_j2_coast(r0, v0):
    """The coast by another formulation: RK45 on Cartesian states, J2's acceleration from the
    gradient of the potential U = mu/r (1 - J2 (RE/r)^2 (3 sin^2(lat) - 1)/2) written here in
    spherical terms (radial and latitudinal components), the interface by dense output."""
    def acc(r):
        rr = np.linalg.norm(r)
        s = r[2] / rr  # sin(latitude)
        c = math.hypot(r[0], r[1]) / rr
        q = J2 * (RE / rr) ** 2
        g_r = -MU / rr**2 * (1.0 - 1.5 * q * (3.0 * s * s - 1.0))  # dU/dr
        g_lat = -MU / rr**2 * 3.0 * q * s * c  # (1/r) dU/dlat
        e_r = r / rr
        e_lat = np.array([-s * r[0], -s * r[1], c * c * rr]) / (rr * c)  # northward
        return g_r * e_r + g_lat * e_lat

    def ei(_t, y):
        return np.linalg.norm(y[:3]) - R_EI

    ei.terminal, ei.direction = True, -1
    sol = solve_ivp(lambda t, y: np.r_[y[3:], acc(y[:3])], (0.0, 4000.0), np.r_[r0, v0],
                    method="RK45", rtol=1e-10, atol=1e-6, events=ei)
    y = sol.y_events[0][0]
    gamma = math.asin(float(y[:3] @ y[3:]) / (np.linalg.norm(y[:3]) * np.linalg.norm(y[3:])))
    return float(sol.t_events[0][0]), gamma


@pytest.mark.parametrize("u_deg", [280.0, 0.0, 45.0])
def test_j2_coast_against_an_independent_integration(u_deg):
    """With J2 at 62.9 deg: the entry time within 1 s and the angle within 0.01 deg of the
    independent integration (they agree far closer: 1e-3 s); and J2 matters at this
    inclination (it moves the entry by more than 20 s against the conic from u = 280 deg)."""
    pos, vel = _release()
    r0, v0 = _placed(pos, vel, u_deg)
    coast = coast_to_interface(r0, v0, GravityField(MU, J2))
    t_ref, gamma_ref = _independent_j2_coast(r0, v0)
    assert coast.time_from_release_s == pytest.approx(t_ref, abs=1.0)
    assert math.degrees(coast.flight_path_angle_rad) == pytest.approx(math.degrees(gamma_ref),
                                                                      abs=0.01)
    assert coast.time_from_release_s == pytest.approx(t_ref, abs=0.01)
    if u_deg == 280.0:
        conic = entry_interface(pos, vel)
        assert abs(coast.time_from_release_s - conic.time_from_release_s) > 20.0


def test_planar_mother_at_62_9_deg_follows_a_3d_integration():
    """The planar model's mother (the in-plane J2 at the argument of latitude, the plane
    turning at the secular J2 rate) against the same mother integrated in 3-D over 2.8 orbits:
    radius within 30 m, radial rate within 0.03 m/s, node and argument of latitude within
    0.03 deg. An equatorial J2 (the old model) is 6 km off the 3-D radius there."""
    cfg = MissionConfig(model="full", gravity="exact_j2")
    dyn = dynamics_for(cfg)
    y0 = dyn.initial_state(0.0, 0.0, 0.0, 25_000.0)

    def mother(dynamics):
        def f(_t, m):
            d = dynamics.derivatives([m[0], 0.0, 0.0, 25_000.0, 0.0, 25_000.0, *m[1:]], 0.0)
            return [d[0], d[6], d[7], d[8]]
        return f

    t_end = 15_000.0
    planar = solve_ivp(mother(dyn), (0.0, t_end), [y0[0], *y0[6:]], method="DOP853",
                       rtol=1e-12, atol=1e-9).y[:, -1]
    inc = math.radians(cfg.orbit_inclination_deg)
    radial, along = orbit_frame(inc, 0.0, 0.0)
    field = GravityField(MU, J2)

    def f3(_t, y):
        from tether_deployer.core.gravity import gravity_mps2
        return [*y[3:], *gravity_mps2(y[0], y[1], y[2], field.mu_m3_s2, field.j2)]

    y3 = solve_ivp(f3, (0.0, t_end), np.r_[y0[6] * radial, y0[8] / y0[6] * along],
                   method="DOP853", rtol=1e-12, atol=1e-6).y[:, -1]
    r3 = float(np.linalg.norm(y3[:3]))
    h3 = np.cross(y3[:3], y3[3:])
    node3 = math.atan2(h3[0], -h3[1])
    n_hat = np.array([math.cos(node3), math.sin(node3), 0.0])
    u3 = math.atan2(float(y3[:3] @ np.cross(h3 / np.linalg.norm(h3), n_hat)) * -1.0,
                    float(y3[:3] @ n_hat))
    node, u = OrbitPlane.of(cfg).at(planar[0])
    assert planar[1] == pytest.approx(r3, abs=30.0)
    assert planar[2] == pytest.approx(float(y3[:3] @ y3[3:]) / r3, abs=0.03)
    assert math.degrees(node - node3) == pytest.approx(0.0, abs=0.03)
    assert math.degrees(math.remainder(-u - u3, 2 * math.pi)) == pytest.approx(0.0, abs=0.03)
    equatorial = dynamics_for(MissionConfig(model="full", gravity="exact_j2",
                                            orbit_inclination_deg=0.0))
    flat = solve_ivp(mother(equatorial), (0.0, t_end), [0.0, *equatorial.initial_state(
        0.0, 0.0, 0.0, 25_000.0)[6:]], method="DOP853", rtol=1e-12, atol=1e-9).y[:, -1]
    assert abs(flat[1] - r3) > 3_000.0


def test_field_outcome_reads_the_mothers_state_and_the_plane():
    """release_outcome_in_field: the paper's and the two-body figures are core.perigee's, the
    coast's perigee lies below the two-body one's by J2's pull where the orbit is low in
    latitude at the perigee, and without J2 it is the two-body perigee."""
    r, omega, length = 6_645_000.0, math.sqrt(MU / 6_645_000.0**3), 25_600.0
    rate = math.sqrt(3.0) * math.sin(math.radians(75.0)) * omega
    plane = OrbitPlane(math.radians(62.9), 0.0, 0.0, 0.0, J2, r)
    with_j2 = release_outcome_in_field(r, 0.0, omega, 0.0, rate, length, 0.0,
                                       GravityField(MU, J2), plane, math.radians(284.0))
    point = release_outcome_in_field(r, 0.0, omega, 0.0, rate, length, 0.0,
                                     GravityField(MU, 0.0), plane, math.radians(284.0))
    ref = free_libration_release(length, math.radians(75.0), r)
    assert point.delta_h_m == pytest.approx(ref.delta_h_m, rel=1e-12)
    assert point.delta_h_two_body_m == pytest.approx(ref.delta_h_two_body_m, rel=1e-12)
    assert point.delta_h_coast_m == pytest.approx(ref.delta_h_two_body_m, abs=1.0)
    assert abs(with_j2.delta_h_coast_m - point.delta_h_coast_m) > 5_000.0
    assert with_j2.entry()["time_from_release_s"] == with_j2.coast.time_from_release_s


def test_default_mission_at_exact_j2_against_the_outside_integration(capsys):
    """`simulate --set gravity=exact_j2 --json` (config/aslanov2015.yaml's mission): the
    perigee change of the integrated coast within 0.5 km of the issue's outside figure
    (-340.1 km), the entry within 1.5 s of its 1,123.0 s (measured: 1,124.2 s) and 0.01 deg of
    -1.355 deg (-1.349); the two-body figures of the same release are 15 km off; the landing
    comes from that coast and carries the modelled uncertainty (core.descent)."""
    from tether_deployer import cli
    from tether_deployer.core.descent import DELIVERY_UNCERTAINTY

    assert cli.main(["simulate", "--config", "config/aslanov2015.yaml", "--set",
                     "gravity=exact_j2", "--json"]) == 0
    release = json.loads(capsys.readouterr().out)["release"]
    assert release["coast_gravity"] == "exact_j2"
    assert release["delta_h_coast_m"] / 1e3 == pytest.approx(-340.1, abs=0.5)
    entry = release["entry"]
    assert entry["time_from_release_s"] == pytest.approx(1123.0, abs=1.5)
    assert math.degrees(entry["flight_path_angle_rad"]) == pytest.approx(-1.355, abs=0.01)
    assert abs(release["delta_h_two_body_m"] - release["delta_h_coast_m"]) > 10e3
    landing = release["landing"]
    assert landing["coast_time_s"] == pytest.approx(entry["time_from_release_s"], abs=1e-6)
    assert landing["landing_uncertainty_km"] == DELIVERY_UNCERTAINTY["exact_j2"]["landing_km"]
    assert landing["entry_time_uncertainty_s"] == DELIVERY_UNCERTAINTY["exact_j2"][
        "entry_time_s"]


@pytest.mark.parametrize(("value", "uncertainty", "text"), [
    (10480.7, 70.0, "10480"), (1124.17, 1.9, "1124"), (-1.34923, 0.0012, "-1.349"),
    (-340.25, 4.1, "-340"), (16.611, 0.63, "16.6"), (1124.4, 39.6, "1120")])
def test_figures_are_printed_to_the_digits_their_uncertainty_allows(value, uncertainty, text):
    from tether_deployer.core.descent import rounded

    assert rounded(value, uncertainty) == text
