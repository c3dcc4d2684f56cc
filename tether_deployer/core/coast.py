"""The released capsule's drag-free coast in the mother's own field, integrated (issue 22).

With gravity 'exact' or 'exact_j2' the mother is integrated in a field (core.gravity); the
capsule released from it flies the same field, so its coast to the entry interface is
integrated too, not taken from the two-body conic (core.entry, which stays the coast of the
linearised models, whose mother flies the conic). In the Earth-centred inertial frame (z the
Earth's axis, x to the Greenwich meridian at t = 0, as core.descent):

    dr/dt = v,   dv/dt = g(r)        (core.gravity.gravity_mps2: point mass, J2 with exact_j2)

scipy DOP853 (rtol 1e-11), two events of the integration:
  interface  |r| = R_E + 120 km falling: the entry (time, speed, flight-path angle, range);
  perigee    r . v through 0 rising: the first minimum of the radius of the drag-free flight
             (terminal; past the interface the flight is continued without air).

The perigee is that minimum radius (the lowest point the capsule would reach in vacuum), not
the osculating perigee of some instant: with J2 the osculating perigee wanders along the orbit
(by 23 km over the default coast), and only the flown minimum is a point of the trajectory; it
is also what the two-body perigee is in the conic's case (test_core_coast binds them at J2 = 0).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .constants import EARTH_RADIUS_M, ENTRY_INTERFACE_ALTITUDE_M
from .gravity import GravityField, OrbitPlane, gravity_mps2, orbit_frame
from .perigee import (
    capsule_inertial_state,
    paper_delta_h_m,
    paper_release_speed_mps,
    two_body_orbit,
)

#: The coast's integration tolerances (positions in m, velocities in m/s).
COAST_RTOL = 1e-11
COAST_ATOL = (1e-4, 1e-4, 1e-4, 1e-7, 1e-7, 1e-7)


@dataclass(frozen=True)
class Coast:
    """The integrated coast from the release (SI, rad; inertial frame)."""

    reaches: bool  # the entry interface is reached before the perigee
    perigee_radius_m: float  # first minimum radius of the drag-free flight
    perigee_time_s: float  # from release
    time_from_release_s: float  # to the interface (NaN if not reached)
    speed_mps: float  # inertial, at the interface
    flight_path_angle_rad: float  # at the interface, < 0
    range_angle_rad: float  # central angle from release to the interface
    interface_position_m: tuple[float, float, float]
    interface_velocity_mps: tuple[float, float, float]
    true_anomaly_rad: float = float("nan")  # the osculating conic's at the interface

    @property
    def perigee_altitude_m(self) -> float:
        return self.perigee_radius_m - EARTH_RADIUS_M


def coast_to_interface(position_m, velocity_mps, field: GravityField,
                       altitude_m: float = ENTRY_INTERFACE_ALTITUDE_M) -> Coast | None:
    """The capsule from inertial (position, velocity) [m, m/s] in field: the interface and the
    perigee as events. None when it is not bound (energy >= 0) or starts inside the interface."""
    r0 = np.asarray(position_m, float)
    v0 = np.asarray(velocity_mps, float)
    r_ei = EARTH_RADIUS_M + altitude_m
    mu, j2 = field.mu_m3_s2, field.j2
    radius0 = float(np.linalg.norm(r0))
    energy = 0.5 * float(v0 @ v0) - mu / radius0
    if energy >= 0.0 or radius0 <= r_ei:
        return None
    period = 2.0 * math.pi * math.sqrt((-mu / (2.0 * energy)) ** 3 / mu)

    def rhs(_t, y):
        gx, gy, gz = gravity_mps2(y[0], y[1], y[2], mu, j2)
        return [y[3], y[4], y[5], gx, gy, gz]

    def interface(_t, y):
        return math.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]) - r_ei

    def perigee(_t, y):
        # r . v rising through 0: a minimum (a release past its apogee starts below 0, one
        # before it passes the apogee falling through 0 first; both are ignored until then)
        return y[0] * y[3] + y[1] * y[4] + y[2] * y[5]

    interface.direction = -1.0
    perigee.direction, perigee.terminal = 1.0, True
    sol = solve_ivp(rhs, (0.0, 1.5 * period), np.r_[r0, v0], method="DOP853", rtol=COAST_RTOL,
                    atol=COAST_ATOL, events=(interface, perigee))
    if not sol.t_events[1].size:  # no minimum within 1.5 periods: cannot be (bound orbit)
        raise RuntimeError(f"coast: no perigee within {1.5 * period:.0f} s ({sol.message})")
    perigee_y = sol.y_events[1][0]
    perigee_r = float(np.linalg.norm(perigee_y[:3]))
    nan = float("nan")
    if not sol.t_events[0].size:
        return Coast(False, perigee_r, float(sol.t_events[1][0]), nan, nan, nan, nan,
                     (nan, nan, nan), (nan, nan, nan))
    ye = sol.y_events[0][0]
    pos, vel = ye[:3], ye[3:]
    speed = float(np.linalg.norm(vel))
    gamma = math.asin(float(pos @ vel) / (float(np.linalg.norm(pos)) * speed))
    cos_range = float(r0 @ pos) / (radius0 * float(np.linalg.norm(pos)))
    sin_range = float(np.linalg.norm(np.cross(r0, pos))) / (radius0 * float(np.linalg.norm(pos)))
    range_angle = math.atan2(sin_range, cos_range)
    if range_angle < 0.5 * math.pi and float(sol.t_events[0][0]) > 0.5 * period:
        range_angle = 2.0 * math.pi - range_angle  # more than half a revolution (cannot be here)
    return Coast(True, perigee_r, float(sol.t_events[1][0]), float(sol.t_events[0][0]), speed,
                 gamma, range_angle, tuple(float(c) for c in pos), tuple(float(c) for c in vel),
                 _osculating_true_anomaly(pos, vel, mu))


def _osculating_true_anomaly(pos, vel, mu: float) -> float:
    """The osculating conic's true anomaly [rad, 0..2 pi) at (pos, vel), in the sense of motion:
    cos nu = e . r / (e r), sin nu = (r . v) |h| / (mu e r)."""
    h = float(np.linalg.norm(np.cross(pos, vel)))
    r = float(np.linalg.norm(pos))
    e_vec = np.cross(vel, np.cross(pos, vel)) / mu - pos / r
    e = float(np.linalg.norm(e_vec))
    return math.atan2(float(pos @ vel) * h / (mu * e * r), float(e_vec @ pos) / (e * r)) % (
        2.0 * math.pi)


def place_in_plane(pos, vel, node_rad: float, u_rad: float, inclination_rad: float):
    """An in-plane state of the mother's radial frame (x radial at the mother, y along its
    motion; core.perigee.capsule_inertial_state) in the inertial frame, the mother at argument
    of latitude u on the plane (inclination, node)."""
    radial, along = orbit_frame(inclination_rad, node_rad, u_rad)
    return (pos[0] * radial + pos[1] * along, vel[0] * radial + vel[1] * along)


@dataclass(frozen=True)
class FieldOutcome:
    """A release at the vertical flown in the mother's field: the paper's and the two-body
    figures (core.perigee.release_outcome) beside the integrated coast's."""

    delta_h_m: float  # the paper's formula
    delta_h_two_body_m: float  # osculating two-body perigee at release minus the mother's R
    delta_h_coast_m: float  # the coast's perigee (minimum radius) minus the mother's R
    perigee_radius_m: float  # the coast's
    perigee_altitude_m: float
    position_m: tuple[float, float, float]  # in-plane (x radial, y along), core.perigee's frame
    velocity_mps: tuple[float, float, float]
    coast: Coast | None

    def entry(self, altitude_m: float = ENTRY_INTERFACE_ALTITUDE_M) -> dict | None:
        """The entry in core.entry.EntryInterface's keys (None if not reached)."""
        c = self.coast
        if c is None or not c.reaches:
            return None
        return {"altitude_m": altitude_m, "speed_mps": c.speed_mps,
                "flight_path_angle_rad": c.flight_path_angle_rad,
                "time_from_release_s": c.time_from_release_s,
                "true_anomaly_rad": c.true_anomaly_rad, "range_angle_rad": c.range_angle_rad}

    def as_dict(self) -> dict:
        return asdict(self)


def release_outcome_in_field(r: float, r_dot: float, theta_dot: float, alpha: float,
                             alpha_rate: float, length: float, length_rate: float,
                             field: GravityField, plane: OrbitPlane,
                             theta: float) -> FieldOutcome:
    """A release from the mother's actual state (R, R_dot, theta_dot at in-plane angle theta)
    in field: the capsule's inertial state (perigee.capsule_inertial_state), placed on the
    plane at theta (OrbitPlane.at), and its coast (coast_to_interface)."""
    pos, vel = capsule_inertial_state(r, r_dot, theta_dot, alpha, alpha_rate, length,
                                      length_rate)
    mu = field.mu_m3_s2
    osc = two_body_orbit(pos, vel, mu)
    dh_paper = paper_delta_h_m(r - length,
                               paper_release_speed_mps(r, length, alpha_rate / theta_dot,
                                                       theta_dot), r, mu)
    node, u = plane.at(theta)
    r_in, v_in = place_in_plane(pos, vel, node, u, plane.inclination_rad)
    coast = coast_to_interface(r_in, v_in, field)
    perigee_r = coast.perigee_radius_m if coast is not None else osc.perigee_radius_m
    return FieldOutcome(dh_paper, osc.perigee_radius_m - r, perigee_r - r, perigee_r,
                        perigee_r - EARTH_RADIUS_M, tuple(float(c) for c in pos),
                        tuple(float(c) for c in vel), coast)


def field_release_record(dyn, y, kinematics, length: float, length_rate: float) -> dict | None:
    """The release record's entries from the mother's field (flight.simulate.release_record
    merges them), or None for the linearised models (their coast is the conic): the coast's
    perigee (perigee_radius_m, perigee_altitude_m, delta_h_coast_m), its entry, the gravity it
    flew and the mother's own R_dot and theta_dot (core.descent.Release.of reads them).
    kinematics: the mother's (R, R_dot, theta_dot) at release (dyn.mother_kinematics(y))."""
    field = getattr(dyn, "field", None)
    if field is None:
        return None
    r, r_dot, theta_dot = (float(v) for v in kinematics)
    out = release_outcome_in_field(r, r_dot, theta_dot, float(y[1]), float(y[2]), length,
                                   length_rate, field, dyn.plane_or_equator, float(y[0]))
    return {"coast_gravity": field.name, "delta_h_coast_m": out.delta_h_coast_m,
            "perigee_radius_m": out.perigee_radius_m,
            "perigee_altitude_m": out.perigee_altitude_m,
            "orbit_radial_rate_mps": r_dot, "true_anomaly_rate_rad_s": theta_dot,
            "entry": out.entry()}
