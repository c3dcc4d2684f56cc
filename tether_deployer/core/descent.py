"""The released capsule from the entry interface to the ground: point-mass flight with drag.

Equations, in the Earth-fixed frame (x to the Greenwich meridian at the equator, z to the north
pole), the air turning with the Earth (no wind), state y = (r, v, Q):

    dr/dt = v
    dv/dt = g(r) - 2 w x v - w x (w x r) - (rho(h) / (2 beta)) |v| v,   beta = m / (Cd A)
    dQ/dt = q = K sqrt(rho / r_n) |v|^3                                 (Sutton-Graves)

g: point mass, or with J2 (descent_gravity); w = (0, 0, EARTH_ROTATION_RAD_S); h: the altitude
above the WGS-84 ellipsoid along the geocentric radius (within tens of metres of the geodetic
height at these altitudes); rho: core.atmosphere, times atmosphere_density_scale. K = 1.7415e-4
kg^0.5/m (Sutton and Graves 1971, NASA TR R-376, Earth air), r_n the nose radius. The
deceleration reported is the aerodynamic one, |drag| / g0. The ground is h = 0.

Before the interface the capsule flies the Keplerian conic of core.entry (closed form, no J2,
no drag above r = R_E + 120 km: that sphere lies above 120 km of ellipsoidal height everywhere)
when the mother flies the conic too (gravity 'linear'); with gravity 'exact' or 'exact_j2' the
coast is integrated in the mother's own field (core.coast, start_in_field).
The orbit plane is placed by the mother's inclination, node and argument of latitude (config
keys); the node is measured from the Greenwich meridian at the mission's start (t = 0), so no
epoch is needed: the Earth has turned EARTH_ROTATION_RAD_S t since.

Two integrators of the same right-hand side (`acceleration`, numpy, any number of samples):
  descend        one capsule, scipy DOP853 (rtol 1e-10) with a ground event: the reference;
  descend_batch  many capsules at once, classical RK4 with a step per sample from its own time
                 scales (drag deceleration time v / a_drag, density scale height over sink
                 rate), bound to descend by test/test_core_descent.py.
start_of (one release) and start_batch (many) place the coast's end on the rotating Earth;
deliver runs start_batch and descend_batch for many missions (simulate and montecarlo).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.integrate import solve_ivp

from .atmosphere import density_function
from .coast import coast_to_interface, place_in_plane
from .constants import (
    EARTH_FLATTENING,
    EARTH_J2,
    EARTH_RADIUS_M,
    EARTH_ROTATION_RAD_S,
    ENTRY_INTERFACE_ALTITUDE_M,
    MU_EARTH_M3_S2,
    STANDARD_GRAVITY_MPS2,
)
from .entry import entry_interface
from .gravity import GravityField, OrbitPlane, gravity_mps2, orbit_frame
from .perigee import capsule_inertial_state
from .rk4 import rk4_step

#: Sutton-Graves constant for Earth air [kg^0.5 / m]: q [W/m^2] = K sqrt(rho / r_n) v^3.
SUTTON_GRAVES_K = 1.7415e-4
#: A descent still in flight after this long from the interface is given up [s].
DESCENT_TIME_LIMIT_S = 4.0 * 3600.0
#: Above the interface by this much, climbing: a skip-out [m].
SKIP_OUT_MARGIN_M = 1000.0
_E2 = EARTH_FLATTENING * (2.0 - EARTH_FLATTENING)  # first eccentricity squared


@dataclass(frozen=True)
class Vehicle:
    """The capsule and the models it flies through (SI)."""

    mass_kg: float
    drag_coefficient: float
    reference_area_m2: float
    nose_radius_m: float
    atmosphere_model: str = "us1976"
    density_scale: float = 1.0
    j2: bool = True
    rotating: bool = True  # False: a fixed Earth (the tests' limit cases)
    mu: float = MU_EARTH_M3_S2

    @property
    def ballistic_coefficient_kg_m2(self) -> float:
        return self.mass_kg / (self.drag_coefficient * self.reference_area_m2)

    @staticmethod
    def of(cfg) -> Vehicle:
        """The capsule of a MissionConfig."""
        return Vehicle(cfg.capsule_mass_kg, cfg.capsule_drag_coefficient,
                       cfg.capsule_reference_area_m2, cfg.capsule_nose_radius_m,
                       cfg.atmosphere_model, cfg.atmosphere_density_scale,
                       cfg.descent_gravity == "j2")


def altitude_m(r):
    """Height above the WGS-84 ellipsoid along the geocentric radius, r: (3, n) Earth-fixed."""
    rr = np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    s2 = (r[2] / rr) ** 2
    return rr - EARTH_RADIUS_M * np.sqrt((1.0 - _E2) / (1.0 - _E2 * (1.0 - s2)))


def acceleration(r, v, beta, vehicle: Vehicle, density):
    """(dv/dt, heat flux q [W/m^2], drag deceleration [m/s^2]) in the Earth-fixed frame for
    states r, v of shape (3, n); beta: ballistic coefficients (n)."""
    x, y, z = r
    rr = np.sqrt(x * x + y * y + z * z)
    gx, gy, gz = gravity_mps2(x, y, z, vehicle.mu, EARTH_J2 if vehicle.j2 else 0.0)
    if vehicle.rotating:
        w = EARTH_ROTATION_RAD_S
        gx = gx + 2.0 * w * v[1] + w * w * x
        gy = gy - 2.0 * w * v[0] + w * w * y
    speed = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    s2 = (z / rr) ** 2
    h = rr - EARTH_RADIUS_M * np.sqrt((1.0 - _E2) / (1.0 - _E2 * (1.0 - s2)))
    rho = vehicle.density_scale * density(h)
    drag = 0.5 * rho * speed / beta  # times v: the drag acceleration
    acc = np.stack((gx - drag * v[0], gy - drag * v[1], gz - drag * v[2]))
    q = SUTTON_GRAVES_K * np.sqrt(rho / vehicle.nose_radius_m) * speed**3
    return acc, q, drag * speed


def _derivatives(y, beta, vehicle, density):
    acc, q, _ = acceleration(y[0:3], y[3:6], beta, vehicle, density)
    return np.concatenate((y[3:6], acc, q[None, :]))


# ---------------------------------------------------------------------------------------------
# From the release to the interface: the conic, placed on the rotating Earth

def inertial_to_earth_fixed(r, v, t):
    """Inertial (x to the node's meridian reference at t = 0) to Earth-fixed at time t [s]."""
    a = EARTH_ROTATION_RAD_S * t
    c, s = np.cos(a), np.sin(a)
    rx, ry = c * r[0] + s * r[1], -s * r[0] + c * r[1]
    vx, vy = c * v[0] + s * v[1], -s * v[0] + c * v[1]
    w = EARTH_ROTATION_RAD_S
    return np.array([rx, ry, r[2]]), np.array([vx + w * ry, vy - w * rx, v[2]])


def geodetic_lat_lon_deg(r):
    """Geodetic latitude and longitude [deg] of ground points r (3, n) on the ellipsoid."""
    lat_c = np.arctan2(r[2], np.hypot(r[0], r[1]))
    lat = np.arctan(np.tan(lat_c) / (1.0 - _E2))
    return np.degrees(lat), np.degrees(np.arctan2(r[1], r[0]))


@dataclass(frozen=True)
class Release:
    """What the descent needs of a release (SI, rad): the mother's state and the tether's."""

    time_s: float
    orbit_radius_m: float  # the mother's r, dr/dt, dtheta/dt at release
    radial_rate_mps: float
    true_anomaly_rate_rad_s: float
    alpha_rad: float
    alpha_rate_rad_s: float
    length_m: float
    length_rate_mps: float
    argument_of_latitude_rad: float  # the mother's, at release
    inclination_rad: float
    raan_rad: float  # from the Greenwich meridian at t = 0

    @staticmethod
    def of(cfg, release_time_s, theta, alpha, alpha_rate, length, length_rate,
           kinematics=None) -> Release:
        """From a mission's release (true anomaly theta) and its config's orbit keys.
        kinematics: the mother's own (R, R_dot, theta_dot) at release (exact gravity: the
        release record's); by default the Keplerian orbit's at theta. The plane at theta is
        core.gravity.OrbitPlane's (with exact_j2 the node regresses at the secular J2 rate)."""
        if kinematics is None:
            r, r_dot, theta_dot, _ = cfg.orbit.kinematics(theta)
        else:
            r, r_dot, theta_dot = kinematics
        node, u = OrbitPlane.of(cfg).at(theta)
        return Release(release_time_s, r, r_dot, theta_dot, alpha, alpha_rate, length,
                       length_rate, u, math.radians(cfg.orbit_inclination_deg), node)

    def delayed(self, delay_s: float, mu: float = MU_EARTH_M3_S2) -> Release:
        """The release delay_s later (a cut after the trigger; negative: before it): the
        libration and the mother moved on by a Taylor step of order 2 (the angular equation's
        gradient and Coriolis terms, core.models.libration_acceleration less the orbit's
        forcing), for delays well below a libration (seconds against ~3,000 s)."""
        if delay_s == 0.0:
            return self
        r, td, a, ad = (self.orbit_radius_m, self.true_anomaly_rate_rad_s, self.alpha_rad,
                        self.alpha_rate_rad_s)
        acc = (-3.0 * mu / r**3 * math.sin(a) * math.cos(a)
               - 2.0 * self.length_rate_mps / self.length_m * (ad + td))
        d = delay_s
        return replace(self, time_s=self.time_s + d, orbit_radius_m=r + self.radial_rate_mps * d,
                       alpha_rad=a + ad * d + 0.5 * acc * d * d, alpha_rate_rad_s=ad + acc * d,
                       length_m=self.length_m + self.length_rate_mps * d,
                       argument_of_latitude_rad=self.argument_of_latitude_rad + td * d)

    def capsule_state(self):
        """The capsule's (position, velocity) just after the cut, in the orbit's plane
        (core.perigee.capsule_inertial_state)."""
        return capsule_inertial_state(self.orbit_radius_m, self.radial_rate_mps,
                                      self.true_anomaly_rate_rad_s, self.alpha_rad,
                                      self.alpha_rate_rad_s, self.length_m,
                                      self.length_rate_mps)

    def capsule_state_inertial(self):
        """capsule_state placed in the Earth-centred inertial frame by the mother's plane
        (core.coast.place_in_plane): where a coast in the mother's field starts."""
        pos, vel = self.capsule_state()
        return place_in_plane(pos, vel, self.raan_rad, self.argument_of_latitude_rad,
                              self.inclination_rad)


@dataclass(frozen=True)
class Start:
    """The capsule at release and at the interface (Earth-fixed, SI)."""

    release_position_m: np.ndarray  # Earth-fixed at release
    release_velocity_mps: np.ndarray  # relative to the Earth
    interface_time_s: float  # mission time at the interface
    interface_position_m: np.ndarray
    interface_velocity_mps: np.ndarray
    entry_speed_mps: float  # inertial, core.entry's
    entry_flight_path_angle_rad: float
    coast_s: float  # release to interface


def start_of(release: Release, mu: float = MU_EARTH_M3_S2) -> Start | None:
    """The capsule's conic from release to the interface (core.entry), placed in the Earth-fixed
    frame; None when it does not reach the interface (perigee above it)."""
    pos, vel = release.capsule_state()
    entry = entry_interface(pos, vel, mu)
    if entry is None:
        return None
    inc, node = release.inclination_rad, release.raan_rad
    u0 = release.argument_of_latitude_rad + math.atan2(pos[1], pos[0])
    radial, along = orbit_frame(inc, node, u0)
    r0 = float(np.hypot(pos[0], pos[1]))
    v_radial = (pos[0] * vel[0] + pos[1] * vel[1]) / r0
    v_along = (pos[0] * vel[1] - pos[1] * vel[0]) / r0
    r_rel, v_rel = inertial_to_earth_fixed(r0 * radial, v_radial * radial + v_along * along,
                                           release.time_s)
    u1 = u0 + entry.range_angle_rad
    radial, along = orbit_frame(inc, node, u1)
    r_ei = EARTH_RADIUS_M + entry.altitude_m
    g = entry.flight_path_angle_rad
    v_ei = entry.speed_mps * (math.sin(g) * radial + math.cos(g) * along)
    t_ei = release.time_s + entry.time_from_release_s
    r_ei, v_ei = inertial_to_earth_fixed(r_ei * radial, v_ei, t_ei)
    return Start(r_rel, v_rel, t_ei, r_ei, v_ei, entry.speed_mps, g, entry.time_from_release_s)


def start_in_field(release: Release, field: GravityField) -> Start | None:
    """start_of with the coast integrated in field (core.coast.coast_to_interface: the mother's
    own gravity, exact or exact_j2) instead of the conic; None when it does not reach the
    interface."""
    r_in, v_in = release.capsule_state_inertial()
    coast = coast_to_interface(r_in, v_in, field)
    if coast is None or not coast.reaches:
        return None
    r_rel, v_rel = inertial_to_earth_fixed(r_in, v_in, release.time_s)
    t_ei = release.time_s + coast.time_from_release_s
    r_ei, v_ei = inertial_to_earth_fixed(np.array(coast.interface_position_m),
                                         np.array(coast.interface_velocity_mps), t_ei)
    return Start(r_rel, v_rel, t_ei, r_ei, v_ei, coast.speed_mps, coast.flight_path_angle_rad,
                 coast.time_from_release_s)


def start_batch(releases, mu: float = MU_EARTH_M3_S2) -> dict:
    """start_of for many releases at once (numpy): arrays over the releases, NaN and
    reaches = False where the conic does not reach the interface. The same steps as
    perigee.capsule_inertial_state, entry.entry_interface and start_of, bound to them by
    test/test_core_descent.py (1e-9 relative)."""
    def col(name):
        return np.array([getattr(rel, name) for rel in releases], dtype=float)

    r, r_dot, theta_dot = col("orbit_radius_m"), col("radial_rate_mps"), col(
        "true_anomaly_rate_rad_s")
    alpha, alpha_rate, length, length_rate = (col("alpha_rad"), col("alpha_rate_rad_s"),
                                              col("length_m"), col("length_rate_mps"))
    # perigee.capsule_inertial_state
    ca, sa = np.cos(alpha), np.sin(alpha)
    w = alpha_rate + theta_dot
    x, y = r - length * ca, -length * sa
    vx = r_dot - length_rate * ca + length * w * sa
    vy = r * theta_dot - length_rate * sa - length * w * ca
    # entry.entry_interface
    r_ei = EARTH_RADIUS_M + ENTRY_INTERFACE_ALTITUDE_M
    r0 = np.hypot(x, y)
    h = x * vy - y * vx
    energy = 0.5 * (vx * vx + vy * vy) - mu / r0
    with np.errstate(divide="ignore", invalid="ignore"):
        a = -mu / (2.0 * energy)
        p = h * h / mu
        ex, ey = vy * h / mu - x / r0, -vx * h / mu - y / r0
        e = np.hypot(ex, ey)
        reaches = (energy < 0.0) & (r0 > r_ei) & (p / (1.0 + e) < r_ei) & (e >= 1e-12)
        two_pi = 2.0 * math.pi
        nu0 = (np.copysign(1.0, h) * (np.arctan2(y, x) - np.arctan2(ey, ex))) % two_pi
        nu_ei = two_pi - np.arccos(np.clip((p / r_ei - 1.0) / e, -1.0, 1.0))
        nu_ei = np.where(nu0 > nu_ei, nu_ei + two_pi, nu_ei)
        n = np.sqrt(mu / a**3)

        def mean_anomaly(nu):
            turns, rest = np.divmod(nu, two_pi)
            big_e = (2.0 * np.arctan2(np.sqrt(1.0 - e) * np.sin(rest / 2.0),
                                      np.sqrt(1.0 + e) * np.cos(rest / 2.0))) % two_pi
            return two_pi * turns + big_e - e * np.sin(big_e)

        coast = (mean_anomaly(nu_ei) - mean_anomaly(nu0)) / n
        speed = np.sqrt(mu * (2.0 / r_ei - 1.0 / a))
        gamma = np.arctan2(e * np.sin(nu_ei), 1.0 + e * np.cos(nu_ei))
    # start_of: the plane, then the Earth-fixed frame at release and at the interface
    inc, node, t_rel = col("inclination_rad"), col("raan_rad"), col("time_s")
    u0 = col("argument_of_latitude_rad") + np.arctan2(y, x)
    radial, along = orbit_frame(inc, node, u0)
    r_rel, v_rel = inertial_to_earth_fixed(r0 * radial, ((x * vx + y * vy) / r0) * radial
                                           + ((x * vy - y * vx) / r0) * along, t_rel)
    radial, along = orbit_frame(inc, node, u0 + (nu_ei - nu0))
    r_i, v_i = inertial_to_earth_fixed(
        r_ei * radial, speed * (np.sin(gamma) * radial + np.cos(gamma) * along), t_rel + coast)
    out = {"reaches": reaches, "release_position_m": r_rel, "release_velocity_mps": v_rel,
           "interface_time_s": t_rel + coast, "interface_position_m": r_i,
           "interface_velocity_mps": v_i, "entry_speed_mps": speed,
           "entry_flight_path_angle_rad": gamma, "coast_s": coast}
    for key, value in out.items():
        if key != "reaches":
            out[key] = np.where(reaches, value, np.nan)
    return out


def ranges_m(release_r, release_v, ground_r):
    """(downrange, crossrange) [m] of ground points from the release, on the sphere of
    EARTH_RADIUS_M: along the great circle through the point below the release in the direction
    of the Earth-relative velocity there, and off it (positive to the left of the track)."""
    p0 = release_r / np.linalg.norm(release_r, axis=0)
    normal = np.cross(p0, release_v, axis=0)
    normal = normal / np.linalg.norm(normal, axis=0)
    ahead = np.cross(normal, p0, axis=0)
    land = ground_r / np.linalg.norm(ground_r, axis=0)
    down = np.arctan2(np.sum(land * ahead, axis=0), np.sum(land * p0, axis=0))
    cross = np.arcsin(np.clip(np.sum(land * normal, axis=0), -1.0, 1.0))
    return EARTH_RADIUS_M * down, EARTH_RADIUS_M * cross


# ---------------------------------------------------------------------------------------------
# The atmospheric flight

OUTCOMES = ("landed", "skip_out", "time_limit")


@dataclass(frozen=True)
class Descent:
    """A descent from the interface (SI; the landing point in degrees, named so)."""

    outcome: str  # landed, skip_out, time_limit
    flight_time_s: float  # interface to ground
    landing_position_m: tuple[float, float, float]  # Earth-fixed
    landing_latitude_deg: float  # geodetic
    landing_longitude_deg: float
    landing_speed_mps: float
    peak_deceleration_g: float
    peak_deceleration_altitude_m: float
    peak_heat_flux_w_m2: float
    heat_load_j_m2: float

    def as_dict(self) -> dict:
        return asdict(self)


def descend(r0, v0, vehicle: Vehicle, rtol: float = 1e-10,
            stop_altitude_m: float = 0.0, density=None) -> Descent:
    """One capsule from Earth-fixed (r0, v0) to the ground: scipy DOP853, the reference.
    Peaks are found on the dense output (every 0.05 s around the peak). density: a vectorised
    density function of the altitude (default: the vehicle's atmosphere model)."""
    density = density or density_function(vehicle.atmosphere_model)
    beta = np.array([vehicle.ballistic_coefficient_kg_m2])
    r_top = EARTH_RADIUS_M + ENTRY_INTERFACE_ALTITUDE_M + SKIP_OUT_MARGIN_M

    def rhs(_t, y):
        return _derivatives(y.reshape(7, -1), beta, vehicle, density).ravel()

    def ground(_t, y):
        return altitude_m(y[:3, None])[0] - stop_altitude_m

    def skip(_t, y):
        return math.sqrt(y[0] ** 2 + y[1] ** 2 + y[2] ** 2) - r_top

    ground.terminal, ground.direction = True, -1
    skip.terminal, skip.direction = True, 1
    y0 = np.concatenate((np.asarray(r0, float), np.asarray(v0, float), [0.0]))
    sol = solve_ivp(rhs, (0.0, DESCENT_TIME_LIMIT_S), y0, method="DOP853", rtol=rtol,
                    atol=np.r_[1e-4 * np.ones(3), 1e-7 * np.ones(3), 1e-3], events=(ground, skip),
                    dense_output=True)
    if sol.t_events[0].size:
        outcome, t_end, y_end = "landed", sol.t_events[0][0], sol.y_events[0][0]
    elif sol.t_events[1].size:
        outcome, t_end, y_end = "skip_out", sol.t_events[1][0], sol.y_events[1][0]
    else:
        outcome, t_end, y_end = "time_limit", sol.t[-1], sol.y[:, -1]
    # peaks: on the solver's steps, then on a fine grid about the largest
    t_steps = sol.t[sol.t <= t_end]
    decel_steps = acceleration(sol.y[:3, :t_steps.size], sol.y[3:6, :t_steps.size],
                               beta, vehicle, density)
    peaks = []
    for series in (decel_steps[2], decel_steps[1]):
        k = int(np.argmax(series))
        lo, hi = t_steps[max(k - 1, 0)], t_steps[min(k + 1, t_steps.size - 1)]
        t_fine = np.linspace(lo, hi, max(3, int((hi - lo) / 0.05) + 1))
        y_fine = sol.sol(t_fine)
        a_f, q_f, d_f = acceleration(y_fine[:3], y_fine[3:6], beta, vehicle, density)
        j = int(np.argmax(d_f if series is decel_steps[2] else q_f))
        peaks.append((d_f[j], q_f[j], altitude_m(y_fine[:3, j:j + 1])[0]))
    lat, lon = geodetic_lat_lon_deg(y_end[:3, None])
    return Descent(outcome, float(t_end), tuple(float(c) for c in y_end[:3]), float(lat[0]),
                   float(lon[0]), float(np.linalg.norm(y_end[3:6])),
                   float(peaks[0][0] / STANDARD_GRAVITY_MPS2), float(peaks[0][2]),
                   float(peaks[1][1]), float(y_end[6]))


#: descend_batch's step: this fraction of the drag's deceleration time v / a_drag and of the
#: time to sink one density scale height (7 km) at the sink rate, within [STEP_MIN, STEP_MAX].
#: (0.5, 0.1, 60 s: the landing point within 1 m of descend's, peaks within 2e-4 on the default
#: mission; test/test_core_descent.py and bench/bench_montecarlo.py measure it.)
STEP_DRAG_FRACTION = 0.5
STEP_SINK_FRACTION = 0.1
STEP_MIN_S, STEP_MAX_S = 0.01, 60.0
_SCALE_HEIGHT_M = 7000.0


def _step_lengths(y, drag_decel, scale):
    speed = np.sqrt(y[3] ** 2 + y[4] ** 2 + y[5] ** 2)
    rr = np.sqrt(y[0] ** 2 + y[1] ** 2 + y[2] ** 2)
    sink = np.abs(y[0] * y[3] + y[1] * y[4] + y[2] * y[5]) / rr
    dt = np.minimum(scale * STEP_DRAG_FRACTION * speed / np.maximum(drag_decel, 1e-300),
                    scale * STEP_SINK_FRACTION * _SCALE_HEIGHT_M / np.maximum(sink, 1e-300))
    return np.clip(dt, STEP_MIN_S * scale, STEP_MAX_S * scale)


def descend_batch(r0, v0, vehicle: Vehicle, beta, density_scale=None, step_scale: float = 1.0,
                  stop_altitude_m: float = 0.0, density=None, nose_radius_m=None) -> dict:
    """Many capsules from Earth-fixed r0, v0 (3, n) to the ground, RK4 with a step per sample.

    beta: ballistic coefficients (n); density_scale: per-sample factors on the density (n) or
    None (vehicle.density_scale); nose_radius_m: per sample (n) or None (the vehicle's); the
    vehicle gives the rest (its own mass, Cd, A are not used).
    step_scale scales every step (a convergence test halves it). Returns arrays: outcome (str),
    flight_time_s, landing_x/y/z_m, landing_latitude_deg, landing_longitude_deg,
    landing_speed_mps, peak_deceleration_g, peak_deceleration_altitude_m, peak_heat_flux_w_m2,
    heat_load_j_m2. Peaks are taken at the steps' start states.
    """
    base = density or density_function(vehicle.atmosphere_model)
    n = np.shape(r0)[1]
    y = np.concatenate((np.asarray(r0, float), np.asarray(v0, float), np.zeros((1, n))))
    beta = np.broadcast_to(np.asarray(beta, float), (n,)).copy()
    scale = np.full(n, vehicle.density_scale) if density_scale is None else np.broadcast_to(
        np.asarray(density_scale, float), (n,)).copy()
    one = Vehicle(vehicle.mass_kg, vehicle.drag_coefficient, vehicle.reference_area_m2,
                  vehicle.nose_radius_m, vehicle.atmosphere_model, 1.0, vehicle.j2,
                  vehicle.rotating, vehicle.mu)
    out = {k: np.full(n, np.nan) for k in (
        "flight_time_s", "landing_x_m", "landing_y_m", "landing_z_m", "landing_speed_mps",
        "peak_deceleration_g", "peak_deceleration_altitude_m", "peak_heat_flux_w_m2",
        "heat_load_j_m2")}
    outcome = np.full(n, "time_limit", dtype=object)
    peak_d, peak_q, peak_h = np.zeros(n), np.zeros(n), np.full(n, np.nan)
    t = np.zeros(n)
    idx = np.arange(n)
    r_top = EARTH_RADIUS_M + ENTRY_INTERFACE_ALTITUDE_M + SKIP_OUT_MARGIN_M
    h0 = altitude_m(y[:3]) - stop_altitude_m

    def density(h, cols):
        return cols * base(h)

    def f(yy, cols_beta, cols_scale):
        acc, q, d = acceleration(yy[0:3], yy[3:6], cols_beta, one,
                                 lambda h: density(h, cols_scale))
        return np.concatenate((yy[3:6], acc, q[None, :])), q, d

    def slope(yy, cols_beta, cols_scale):
        return f(yy, cols_beta, cols_scale)[0]

    while idx.size:
        k1, q, d = f(y, beta, scale)
        better = d > peak_d[idx]
        peak_d[idx] = np.where(better, d, peak_d[idx])
        peak_h[idx] = np.where(better, h0 + stop_altitude_m, peak_h[idx])
        peak_q[idx] = np.maximum(peak_q[idx], q)
        dt = np.minimum(_step_lengths(y, d, step_scale), DESCENT_TIME_LIMIT_S - t)
        y1 = rk4_step(slope, y, dt, beta, scale, k1=k1)
        t1 = t + dt
        h1 = altitude_m(y1[:3]) - stop_altitude_m
        landed = h1 <= 0.0
        skipped = ~landed & (np.sqrt(np.sum(y1[:3] ** 2, axis=0)) > r_top)
        timed_out = ~landed & ~skipped & (t1 >= DESCENT_TIME_LIMIT_S)
        ended = landed | skipped | timed_out
        if ended.any():
            s = np.where(landed, h0 / np.maximum(h0 - h1, 1e-300), 1.0)  # linear to the ground
            y_end = y + s * (y1 - y)
            for j, why in ((landed, "landed"), (skipped, "skip_out"), (timed_out, "time_limit")):
                outcome[idx[j]] = why
            e = idx[ended]
            ye = y_end[:, ended]
            out["flight_time_s"][e] = (t + s * dt)[ended]
            out["landing_x_m"][e], out["landing_y_m"][e], out["landing_z_m"][e] = ye[:3]
            out["landing_speed_mps"][e] = np.sqrt(np.sum(ye[3:6] ** 2, axis=0))
            out["heat_load_j_m2"][e] = ye[6]
            keep = ~ended
            idx, y, t, h0 = idx[keep], y1[:, keep], t1[keep], h1[keep]
            beta, scale = beta[keep], scale[keep]
        else:
            y, t, h0 = y1, t1, h1
    land = np.vstack((out["landing_x_m"], out["landing_y_m"], out["landing_z_m"]))
    out["landing_latitude_deg"], out["landing_longitude_deg"] = geodetic_lat_lon_deg(land)
    out["peak_deceleration_g"] = peak_d / STANDARD_GRAVITY_MPS2
    out["peak_deceleration_altitude_m"] = peak_h
    out["peak_heat_flux_w_m2"] = peak_q
    if nose_radius_m is not None:  # q ~ 1 / sqrt(r_n): flown with the vehicle's, then scaled
        factor = np.sqrt(vehicle.nose_radius_m / np.asarray(nose_radius_m, float))
        out["peak_heat_flux_w_m2"] = peak_q * factor
        out["heat_load_j_m2"] = out["heat_load_j_m2"] * factor
    out["outcome"] = outcome
    return out


# ---------------------------------------------------------------------------------------------
# Release to ground for many missions

#: The columns deliver() returns, one entry per mission (NaN where they do not apply).
DELIVERY_COLUMNS = (
    "delivery", "entry_speed_mps", "entry_flight_path_angle_deg", "coast_time_s",
    "time_of_flight_s", "landing_latitude_deg", "landing_longitude_deg", "downrange_m",
    "crossrange_m", "landing_speed_mps", "peak_deceleration_g", "peak_deceleration_altitude_m",
    "peak_heat_flux_w_m2", "heat_load_j_m2")
#: What `delivery` says: landed, or why not.
DELIVERY_OUTCOMES = ("landed", "no_release", "no_reentry", "skip_out", "time_limit")


def _start_column(start: dict, k: int, one: Start | None) -> None:
    """Column k of start_batch's arrays replaced by one release's Start (None: not reached)."""
    start["reaches"][k] = one is not None
    for key in start:
        if key == "reaches":
            continue
        value = None if one is None else getattr(one, key)  # Start's fields: the same names
        column = start[key]
        if column.ndim == 2:
            column[:, k] = np.nan if value is None else value
        else:
            column[k] = np.nan if value is None else value


def deliver(configs, releases, step_scale: float = 1.0) -> dict:
    """From releases to the ground: configs (MissionConfig) and releases (Release, or None
    where the mission did not release), one each. The coast is core.entry's conic (by
    start_batch, start_of's vectorised form), the atmosphere descend_batch (missions of one
    atmosphere and gravity model together). delivery: landed, no_release, no_reentry (perigee
    above the interface), skip_out, time_limit. Downrange and crossrange: ranges_m from the
    point below the release."""
    n = len(configs)
    out = {k: np.full(n, np.nan) for k in DELIVERY_COLUMNS[1:]}
    delivery = np.full(n, "no_release", dtype=object)
    released = [i for i, rel in enumerate(releases) if rel is not None]
    start = start_batch([releases[i] for i in released]) if released else None
    for k, i in enumerate(released):  # exact gravity: the coast in the mother's own field
        field = GravityField.of(configs[i])
        if field is not None:
            _start_column(start, k, start_in_field(releases[i], field))
    flying = []
    for k, i in enumerate(released):
        if start["reaches"][k]:
            flying.append(i)
        else:
            delivery[i] = "no_reentry"
    if released:
        idx = np.array(released)
        out["entry_speed_mps"][idx] = start["entry_speed_mps"]
        out["entry_flight_path_angle_deg"][idx] = np.degrees(start["entry_flight_path_angle_rad"])
        out["coast_time_s"][idx] = start["coast_s"]
    column = {i: k for k, i in enumerate(released)}
    groups: dict = {}
    for i in flying:
        groups.setdefault((configs[i].atmosphere_model, configs[i].descent_gravity), []).append(i)
    for (atmosphere, gravity), sel in groups.items():
        cfgs = [configs[i] for i in sel]
        vehicle = Vehicle(1.0, 1.0, 1.0, 1.0, atmosphere, 1.0, gravity == "j2")
        beta = np.array([c.capsule_mass_kg / (c.capsule_drag_coefficient
                                              * c.capsule_reference_area_m2) for c in cfgs])
        cols = [column[i] for i in sel]
        r0 = start["interface_position_m"][:, cols]
        v0 = start["interface_velocity_mps"][:, cols]
        got = descend_batch(r0, v0, vehicle, beta,
                            np.array([c.atmosphere_density_scale for c in cfgs]), step_scale,
                            nose_radius_m=np.array([c.capsule_nose_radius_m for c in cfgs]))
        idx = np.array(sel)
        delivery[idx] = got["outcome"]
        for key in ("landing_latitude_deg", "landing_longitude_deg", "landing_speed_mps",
                    "peak_deceleration_g", "peak_deceleration_altitude_m",
                    "peak_heat_flux_w_m2", "heat_load_j_m2"):
            out[key][idx] = got[key]
        out["time_of_flight_s"][idx] = out["coast_time_s"][idx] + got["flight_time_s"]
        land = np.vstack([got[f"landing_{c}_m"] for c in "xyz"])
        down, cross = ranges_m(start["release_position_m"][:, cols],
                               start["release_velocity_mps"][:, cols], land)
        out["downrange_m"][idx], out["crossrange_m"][idx] = down, cross
    not_landed = delivery != "landed"
    for key in ("landing_latitude_deg", "landing_longitude_deg", "downrange_m", "crossrange_m",
                "landing_speed_mps", "time_of_flight_s"):
        out[key][not_landed] = np.nan
    out["delivery"] = delivery
    return out


#: The delivery's modelled uncertainty (1 sigma) by the coast's gravity, measured on the
#: default mission by reports/study_coast.py (docs/studies/coast.md, docs/delivery.md): the
#: atmosphere's density (x0.85..1.15, and the exponential table), Cd (+-0.05), the mother's
#: initial near-circular orbit (no circular orbit exists in J2 at 62.9 deg) and the gravity
#: beyond J2, root-sum-square; a coast without J2 (the conic) has J2's whole effect on top.
DELIVERY_UNCERTAINTY = {
    "exact_j2": {"landing_km": 70.0, "entry_time_s": 1.9, "entry_flight_path_angle_deg": 0.0012,
                 "perigee_km": 4.1},
    "conic": {"landing_km": 392.0, "entry_time_s": 39.6, "entry_flight_path_angle_deg": 0.048,
              "perigee_km": 15.6},
}


def uncertainty_of(cfg) -> dict:
    """DELIVERY_UNCERTAINTY of cfg's coast: exact_j2's, or the conic's (linear, exact)."""
    return DELIVERY_UNCERTAINTY["exact_j2" if cfg.gravity == "exact_j2" else "conic"]


def uncertainty_keys(cfg) -> dict:
    """uncertainty_of(cfg) under the names the summaries carry beside the figures."""
    budget = uncertainty_of(cfg)
    return {"landing_uncertainty_km": budget["landing_km"],
            "entry_time_uncertainty_s": budget["entry_time_s"],
            "entry_flight_path_angle_uncertainty_deg": budget["entry_flight_path_angle_deg"],
            "perigee_uncertainty_km": budget["perigee_km"]}


def decimals_for(uncertainty: float) -> int:
    """Decimals to print a figure of this uncertainty with: its last digit the uncertainty's
    first significant one (70 km: tens of km, -1; 1.9 s: whole s, 0; 0.0012 deg: 3)."""
    return -math.floor(math.log10(uncertainty)) if uncertainty > 0.0 else 3


def rounded(value: float, uncertainty: float) -> str:
    """value to the digits uncertainty allows (decimals_for; tens and more as whole numbers)."""
    d = decimals_for(uncertainty)
    return f"{round(value, d):.{max(d, 0)}f}"


def release_of_record(cfg, release: dict) -> Release:
    """The Release of a release record (flight.simulate.release_record): at exact gravity the
    mother's own R, R_dot, theta_dot (the record's), else the Keplerian orbit's."""
    kinematics = None
    if "true_anomaly_rate_rad_s" in release:  # exact gravity: the mother's own state
        kinematics = (release["orbit_radius_m"], release["orbit_radial_rate_mps"],
                      release["true_anomaly_rate_rad_s"])
    return Release.of(cfg, release["time_s"], release["theta_rad"], release["alpha_rad"],
                      release["alpha_rate_rad_s"], release["length_m"],
                      release["length_rate_mps"], kinematics)


def landing_summary(cfg, release: dict) -> dict:
    """The landing of one mission from simulate's summary()['release'] (plain values)."""
    got = deliver([cfg], [release_of_record(cfg, release)])
    out = {k: (v[0].item() if hasattr(v[0], "item") else v[0]) for k, v in got.items()}
    out.update(uncertainty_keys(cfg))  # the modelled uncertainty beside the figures (issue 22)
    return out
