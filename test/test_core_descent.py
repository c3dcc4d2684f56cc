"""core.descent and core.atmosphere: the entry to the ground against independent references.

- Allen and Eggers (NACA TR 1381, 1958): a ballistic entry on a straight line (no gravity, no
  lift, exponential atmosphere) peaks at a_max = V^2 sin|gamma| / (2 e H), at the altitude where
  rho = beta sin|gamma| / H. The model's sphere turns a straight line shallower as it goes (by
  the central angle travelled), so the steepest case is the sharp one.
- core.entry's closed-form 120 km interface: the same right-hand side without air, integrated
  from the release, arrives where and when start_of puts the capsule.
- The Jacobi integral of the rotating frame (no air: v^2/2 + V_J2 - w^2 (x^2 + y^2) / 2).
- descend_batch (RK4, a step per sample) against descend (DOP853, rtol 1e-10).
"""

import json
import math

import numpy as np
import pytest
from ambiance import Atmosphere
from scipy.integrate import solve_ivp

from tether_deployer import cli
from tether_deployer.core import descent as D
from tether_deployer.core.atmosphere import (
    exponential_density,
    exponential_density_scalar,
    us1976_density,
)
from tether_deployer.core.config import MissionConfig
from tether_deployer.core.constants import (
    EARTH_J2,
    EARTH_RADIUS_M,
    EARTH_ROTATION_RAD_S,
    MU_EARTH_M3_S2,
    STANDARD_GRAVITY_MPS2,
)
from tether_deployer.flight.simulate import simulate

H, RHO0 = 7000.0, 1.225


def isothermal(h):
    return RHO0 * np.exp(-np.asarray(h) / H)


def straight_entry(gamma_deg, speed=7500.0):
    g = math.radians(gamma_deg)
    return (np.array([EARTH_RADIUS_M + 120e3, 0.0, 0.0]),
            speed * np.array([math.sin(g), math.cos(g), 0.0]))


@pytest.mark.parametrize("gamma_deg, rel", [(-70.0, 0.003), (-50.0, 0.012)])
def test_peak_deceleration_and_its_altitude_are_allen_and_eggers(gamma_deg, rel):
    vehicle = D.Vehicle(6.0, 0.92, 0.125, 0.2, j2=False, rotating=False, mu=0.0)
    beta = vehicle.ballistic_coefficient_kg_m2
    r0, v0 = straight_entry(gamma_deg)
    s = abs(math.sin(math.radians(gamma_deg)))
    a_max_g = 7500.0**2 * s / (2.0 * math.e * H) / STANDARD_GRAVITY_MPS2
    h_star = H * math.log(RHO0 * H / (beta * s))
    one = D.descend(r0, v0, vehicle, density=isothermal, stop_altitude_m=5e3)
    many = D.descend_batch(r0[:, None], v0[:, None], vehicle, beta, density=isothermal,
                           stop_altitude_m=5e3)
    for peak, h_peak in ((one.peak_deceleration_g, one.peak_deceleration_altitude_m),
                         (many["peak_deceleration_g"][0],
                          many["peak_deceleration_altitude_m"][0])):
        assert peak == pytest.approx(a_max_g, rel=rel)
        assert peak < a_max_g  # the sphere makes the line shallower, never steeper
        assert h_peak == pytest.approx(h_star, abs=100.0)


def default_release(**changes):
    cfg = MissionConfig(model="reduced", **changes)
    rel = simulate(cfg).summary()["release"]
    return cfg, D.Release.of(cfg, rel["time_s"], rel["theta_rad"], rel["alpha_rad"],
                             rel["alpha_rate_rad_s"], rel["length_m"], rel["length_rate_mps"])


def no_air(h):
    return np.zeros_like(np.asarray(h, dtype=float))


def test_the_airless_flight_from_the_release_reaches_core_entrys_interface():
    cfg, release = default_release(orbit_inclination_deg=51.6, orbit_raan_deg=30.0,
                                   initial_argument_of_latitude_deg=10.0)
    start = D.start_of(release)
    vehicle = D.Vehicle(6.0, 0.92, 0.125, 0.2, j2=False)  # core.entry's conic has no J2

    def rhs(_t, y):
        return D._derivatives(y[:, None], np.array([1.0]), vehicle, no_air)[:, 0]

    y0 = np.r_[start.release_position_m, start.release_velocity_mps, 0.0]
    sol = solve_ivp(rhs, (0.0, start.coast_s), y0, method="DOP853", rtol=1e-12, atol=1e-6)
    assert np.linalg.norm(sol.y[:3, -1] - start.interface_position_m) < 1.0  # m
    assert np.linalg.norm(sol.y[3:6, -1] - start.interface_velocity_mps) < 1e-3  # m/s
    # the interface numbers themselves: inertial speed and flight-path angle from the state
    r, v = sol.y[:3, -1], sol.y[3:6, -1]
    v_inertial = v + np.cross([0.0, 0.0, EARTH_ROTATION_RAD_S], r)
    assert np.linalg.norm(r) == pytest.approx(EARTH_RADIUS_M + 120e3, abs=1.0)
    assert np.linalg.norm(v_inertial) == pytest.approx(start.entry_speed_mps, abs=1e-3)
    gamma = math.asin(r @ v_inertial / (np.linalg.norm(r) * np.linalg.norm(v_inertial)))
    assert gamma == pytest.approx(start.entry_flight_path_angle_rad, abs=1e-7)
    entry = simulate(cfg).summary()["release"]["entry"]
    assert start.coast_s == entry["time_from_release_s"]
    assert start.entry_speed_mps == entry["speed_mps"]


def test_the_rotating_frame_keeps_the_jacobi_integral_without_air():
    vehicle = D.Vehicle(6.0, 0.92, 0.125, 0.2, j2=True)
    r0 = np.array([4.0e6, 3.0e6, 3.5e6])
    r0 *= (EARTH_RADIUS_M + 300e3) / np.linalg.norm(r0)
    v0 = np.array([-4000.0, 6000.0, 1000.0])

    def jacobi(y):
        r, v = y[:3], y[3:6]
        rr = np.linalg.norm(r)
        p2 = 1.5 * (r[2] / rr) ** 2 - 0.5
        potential = -MU_EARTH_M3_S2 / rr * (1.0 - EARTH_J2 * (EARTH_RADIUS_M / rr) ** 2 * p2)
        return 0.5 * v @ v + potential - 0.5 * EARTH_ROTATION_RAD_S**2 * (r[0]**2 + r[1]**2)

    def rhs(_t, y):
        return D._derivatives(y[:, None], np.array([1.0]), vehicle, no_air)[:, 0]

    y0 = np.r_[r0, v0, 0.0]
    sol = solve_ivp(rhs, (0.0, 3000.0), y0, method="DOP853", rtol=1e-12, atol=1e-6)
    c0, c1 = jacobi(y0), jacobi(sol.y[:, -1])
    assert abs(c1 - c0) < 1e-9 * abs(c0)
    assert np.linalg.norm(sol.y[:3, -1] - r0) > 1e6  # it went somewhere


@pytest.fixture(scope="module")
def mission_start():
    cfg, release = default_release()
    return cfg, D.start_of(release)


def test_the_batch_descent_matches_the_reference_integration(mission_start):
    cfg, start = mission_start
    vehicle = D.Vehicle.of(cfg)
    beta0 = vehicle.ballistic_coefficient_kg_m2
    cases = [(beta0, 1.0), (0.5 * beta0, 1.0), (2.0 * beta0, 0.5), (beta0, 2.0)]
    many = D.descend_batch(np.repeat(start.interface_position_m[:, None], 4, axis=1),
                           np.repeat(start.interface_velocity_mps[:, None], 4, axis=1),
                           vehicle, [c[0] for c in cases], [c[1] for c in cases])
    for j, (beta, scale) in enumerate(cases):
        v = D.Vehicle(cfg.capsule_mass_kg, cfg.capsule_drag_coefficient,
                      cfg.capsule_mass_kg / (beta * cfg.capsule_drag_coefficient),
                      cfg.capsule_nose_radius_m, cfg.atmosphere_model, scale)
        one = D.descend(start.interface_position_m, start.interface_velocity_mps, v)
        assert many["outcome"][j] == one.outcome == "landed"
        land = np.array([many[f"landing_{c}_m"][j] for c in "xyz"])
        assert np.linalg.norm(land - one.landing_position_m) < 10.0  # m
        assert many["flight_time_s"][j] == pytest.approx(one.flight_time_s, abs=0.05)
        assert many["peak_deceleration_g"][j] == pytest.approx(one.peak_deceleration_g, rel=1e-3)
        assert many["peak_heat_flux_w_m2"][j] == pytest.approx(one.peak_heat_flux_w_m2,
                                                               rel=1e-3)
        assert many["heat_load_j_m2"][j] == pytest.approx(one.heat_load_j_m2, rel=1e-5)
        assert many["landing_latitude_deg"][j] == pytest.approx(one.landing_latitude_deg,
                                                                abs=1e-4)


def test_a_sample_lands_the_same_whatever_its_companions(mission_start):
    """Each sample's arithmetic is its own: bit for bit in any batch (Monte Carlo chunks)."""
    cfg, start = mission_start
    vehicle = D.Vehicle.of(cfg)
    beta = vehicle.ballistic_coefficient_kg_m2 * np.array([1.0, 0.7, 1.3, 0.9])
    r = np.repeat(start.interface_position_m[:, None], 4, axis=1)
    v = np.repeat(start.interface_velocity_mps[:, None], 4, axis=1)
    together = D.descend_batch(r, v, vehicle, beta)
    for j in range(4):
        alone = D.descend_batch(r[:, j:j + 1], v[:, j:j + 1], vehicle, beta[j:j + 1])
        for key, values in together.items():
            assert alone[key][0] == values[j], key


def test_a_fast_shallow_capsule_skips_out_in_both_integrators():
    vehicle = D.Vehicle(6.0, 0.92, 0.125, 0.2, j2=False, rotating=False)
    r0, v0 = straight_entry(-1.0, speed=10500.0)
    assert D.descend(r0, v0, vehicle).outcome == "skip_out"
    many = D.descend_batch(r0[:, None], v0[:, None], vehicle, vehicle.ballistic_coefficient_kg_m2)
    assert many["outcome"][0] == "skip_out"


def test_the_default_capsule_lands_from_the_default_mission(mission_start):
    cfg, start = mission_start
    one = D.descend(start.interface_position_m, start.interface_velocity_mps, D.Vehicle.of(cfg))
    assert one.outcome == "landed"
    # terminal speed at sea level: sqrt(2 beta g / rho0), the drag balancing the weight
    beta = D.Vehicle.of(cfg).ballistic_coefficient_kg_m2
    assert one.landing_speed_mps == pytest.approx(math.sqrt(2 * beta * 9.81 / 1.225), rel=0.02)
    assert -90.0 <= one.landing_latitude_deg <= 90.0


def test_the_exponential_atmosphere_is_vallados_table_and_near_us76():
    h = np.linspace(-1e3, 1.1e6, 2001)
    fast = exponential_density(h)
    for hi, rho in zip(h.tolist(), fast.tolist(), strict=True):
        assert rho == pytest.approx(exponential_density_scalar(hi), rel=1e-14)
    assert exponential_density(120e3) == 2.438e-8  # a base of the table
    # against US76 (ambiance) from 25 to 80 km: within 6 % (below, the one 0-25 km layer of
    # scale height 7.249 km is up to 25 % low near 10 km: hence us1976 as the default)
    band = np.linspace(25e3, 80e3, 56)
    assert np.allclose(exponential_density(band), Atmosphere(band).density, rtol=0.06)
    assert np.allclose(us1976_density(band), Atmosphere(band).density, rtol=1e-4)
    top = us1976_density(np.array([81e3 - 1e-6, 81e3 + 1e-6]))
    assert top[1] == pytest.approx(top[0], rel=1e-6)  # continuous where the tables meet


def test_the_vectorised_start_is_start_of_release_by_release():
    rng = np.random.default_rng(5)
    omega = math.sqrt(MU_EARTH_M3_S2 / 6645e3**3)
    releases = []
    for _ in range(300):
        amp = math.radians(rng.uniform(5.0, 85.0))
        releases.append(D.Release(
            rng.uniform(0.0, 3e4), 6645e3 * rng.uniform(0.98, 1.02), rng.uniform(-30.0, 30.0),
            omega * rng.uniform(0.97, 1.03), rng.uniform(-0.05, 0.05),
            math.sqrt(3.0) * math.sin(amp) * omega * rng.uniform(0.5, 1.2),
            rng.uniform(1e3, 4e4), rng.uniform(-3.0, 3.0), rng.uniform(-7.0, 7.0),
            rng.uniform(0.0, math.pi), rng.uniform(-math.pi, math.pi)))
    many = D.start_batch(releases)
    reached = 0
    for k, rel in enumerate(releases):
        one = D.start_of(rel)
        assert bool(many["reaches"][k]) == (one is not None), k
        if one is None:
            continue
        reached += 1
        for key in ("release_position_m", "release_velocity_mps", "interface_position_m",
                    "interface_velocity_mps"):
            ref = getattr(one, key)
            assert np.linalg.norm(many[key][:, k] - ref) <= 1e-9 * np.linalg.norm(ref), key
        for key in ("interface_time_s", "entry_speed_mps", "entry_flight_path_angle_rad",
                    "coast_s"):
            assert many[key][k] == pytest.approx(getattr(one, key), rel=1e-9, abs=1e-12), key
    assert 50 < reached < 300  # both kinds are in the sample


def test_simulate_reports_the_landing_of_its_release(mission_start, capsys):
    cfg, start = mission_start
    assert cli.main(["simulate", "--model", "reduced", "--json"]) == 0
    landing = json.loads(capsys.readouterr().out)["release"]["landing"]
    one = D.descend(start.interface_position_m, start.interface_velocity_mps, D.Vehicle.of(cfg))
    assert landing["delivery"] == "landed"
    assert landing["landing_latitude_deg"] == pytest.approx(one.landing_latitude_deg, abs=1e-4)
    assert landing["landing_longitude_deg"] == pytest.approx(one.landing_longitude_deg,
                                                             abs=1e-4)
    assert landing["time_of_flight_s"] == pytest.approx(start.coast_s + one.flight_time_s,
                                                        abs=0.05)
    assert landing["entry_flight_path_angle_deg"] == pytest.approx(
        math.degrees(start.entry_flight_path_angle_rad), rel=1e-12)
