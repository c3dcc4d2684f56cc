"""The lumped-mass tether (model 'beads'): N Kelvin-Voigt segments in 3-D at exact gravity.

The standard model of tether deployment studies: the tether is cut into segments, each a
spring-damper that carries no compression, its mass lumped half to each end node (Kruijff's
YES2 deployment simulations: M. Kruijff, "Tethers in Space", PhD thesis, TU Delft, 2011; and
the tether of KiteModels.jl, ufechner7/KiteModels.jl src/KPS3.jl: `calc_res`, spring and
damping constants divided by the segment length, and `loop`, node masses in proportion to it).
What differs from KPS3.jl: there every segment has the same, changing length (no node is ever
added) and a slack segment keeps 5 % of its stiffness against compression; here the segment at
the reel alone changes length and a node is inserted or removed when it passes set lengths (so
that the outer tether keeps its resolution), and a slack segment carries nothing.

Coordinates (chosen so that the mission machinery reads alpha as it reads the other models'):

    y = [theta, alpha, alpha_dot, l, l_dot, l0, R, R_dot, h, beta, beta_dot, P (3k), V (3k)]

- the mother satellite on its orbit in polar coordinates (R, theta, h = R^2 theta_dot) as in
  core.inertial (its out-of-plane motion is not modelled: with the default infinitely heavy
  mother there is none);
- the capsule at rho = -l e_l relative to the mother in the orbital frame (x radial, y
  along-track, z orbit normal), e_l = (cos beta cos alpha, cos beta sin alpha, sin beta):
  alpha is the libration angle in the orbit plane, beta the angle out of it;
- k = N - 1 inner nodes at P relative to the mother in the orbital frame, V their velocity in
  that (rotating) frame, ordered from the reel to the capsule;
- l0 the deployed unstretched length. The segment at the reel has the unstretched length
  l1 = l0 - k ls (ls = initial_length_m / N); the others ls. Paying out or reeling in changes
  l1 only (dl1/dt = dl0/dt, the reel rate).

Forces: inverse-square gravity (J2 with gravity 'exact_j2', at the orbit's inclination: the
polar axis in the orbital frame at the argument of latitude, core.gravity; the mother moves in
its plane, the nodes relative to its whole gravity), the segments'
Kelvin-Voigt tension T = EA e + C de/dt (e the strain of the segment, on its own unstretched
length), zero when slack. Node masses: rho (L_i + L_i+1) / 2, the capsule m_c + rho L_N / 2.
The first node's mass changes with l1: the material comes off the reel with the mother's
velocity, so m_1 dv_1/dt = F_1 + (rho l0_dot / 2)(v_mother - v_1) (momentum is conserved).

Node insertion (l1 >= 2 ls): a node at unstretched distance ls from the first node, its
position and velocity interpolated linearly along the reel segment; with the masses above this
conserves mass and momentum exactly (remesh). Removal (l1 < ls / 2): the first node is dropped,
its mass shared by the second node and the reel's segment; the second node, the same material
point, keeps its velocity (the reel takes the dropped lump's momentum relative to the mother,
as it takes the reeled-in material's), so that the reel segment's strain rate, and the load
cell's tension, do not step. The hysteresis (after an
insertion l1 = ls, after a removal 1.5 ls) keeps the mesh from chattering.

The reel's tension (segment 1) is the tension the mission sees (tension_n: the reel's sensor);
length(y) is the capsule's distance l from the mother.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .constants import EARTH_RADIUS_M
from .gravity import POLAR_Z, OrbitPlane, gravity_mps2
from .inertial import J2_EARTH, MotherInField, mother_initial_state
from .models import ElasticStateAccessors, quasi_static_length_m
from .rk4 import rk4_step

try:  # the compiled right-hand side (core.beads_kernel); the numpy form without numba
    from .beads_kernel import beads_advance, beads_rhs, reel_tension
except ImportError:  # pragma: no cover - numba is in requirements.txt
    beads_rhs = beads_advance = reel_tension = None

#: Callables called with each state advance() reaches (for studies of the tether's shape,
#: reports.study_beads); empty, the default, costs nothing.
observers: list = []

#: RK4's stability limit on the negative real axis is 2.785 (on the imaginary axis 2.828):
#: the fixed steps are kept to this share of it, on the fastest mode's estimate (rk4_substeps)
STABILITY_MARGIN = 0.8

#: RK4 substeps timed at the start of a beads run to estimate its wall time (substep_cost_s):
#: about 1 ms at the default N = 20 (4.5 us a substep, 20 nodes, measured 2026-12-18)
CALIBRATION_SUBSTEPS = 200

FIXED = 11  # the state's fixed part: theta .. beta_dot
INSERT_AT = 2.0  # l1 / ls at which a node is inserted
REMOVE_AT = 0.5  # l1 / ls below which the first node is removed


def node_count(n_states: int) -> int:
    """k, the number of inner nodes of a state of this length."""
    k, rest = divmod(n_states - FIXED, 6)
    if rest or k < 0:
        raise ValueError(f"not a beads state: {n_states} entries")
    return k


class BeadsDynamics(MotherInField, ElasticStateAccessors):
    """Lumped-mass tether of N segments (module docstring). The interface of models.FullDynamics
    (derivatives, length, length_rate, reel_length, tension_n, initial_state) plus the mesh
    (g_remesh, remesh), the mother's kinematics and the tether's shape."""

    name = "beads"
    REEL = 5
    record_width = FIXED  # what simulate keeps of each sample (the node count varies)

    def __init__(self, orbit, stiffness_n: float, damping_n_s: float, capsule_mass_kg: float,
                 segment_length_m: float, linear_density_kg_m: float, j2: bool = False,
                 mother_mass_kg: float = 0.0, out_of_plane_rad: float = 0.0,
                 out_of_plane_rate_rad_s: float = 0.0, plane: OrbitPlane | None = None):
        self.orbit = orbit
        self.plane = plane  # the orbit plane (J2's axis); None: equatorial
        self.stiffness_n, self.damping_n_s = stiffness_n, damping_n_s
        self.capsule_mass_kg = capsule_mass_kg
        self.segment_length_m = segment_length_m
        self.rho = linear_density_kg_m
        self.mother_mass_kg = mother_mass_kg
        self.out_of_plane_rad = out_of_plane_rad
        self.out_of_plane_rate_rad_s = out_of_plane_rate_rad_s
        self._mu = orbit.mu_m3_s2
        self._j2k = 1.5 * (J2_EARTH if j2 else 0.0) * EARTH_RADIUS_M**2
        self._j2 = J2_EARTH if j2 else 0.0
        self._inv_mm = 1.0 / mother_mass_kg if mother_mass_kg > 0.0 else 0.0

    @classmethod
    def from_config(cls, cfg) -> BeadsDynamics:
        return cls(cfg.orbit, cfg.tether_stiffness_n, cfg.tether_damping_n_s,
                   cfg.capsule_mass_kg, cfg.initial_length_m / cfg.tether_segments,
                   cfg.tether_linear_density_kg_m, j2=cfg.gravity == "exact_j2",
                   mother_mass_kg=cfg.mother_mass_kg,
                   out_of_plane_rad=math.radians(cfg.initial_out_of_plane_deg),
                   out_of_plane_rate_rad_s=math.radians(cfg.initial_out_of_plane_rate_deg_s),
                   plane=OrbitPlane.of(cfg))

    # -- geometry ------------------------------------------------------------------------------
    @staticmethod
    def _frame(alpha, beta):
        ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
        e_l = np.array([cb * ca, cb * sa, sb])
        e_a = np.array([-sa, ca, 0.0])
        e_b = np.array([-sb * ca, -sb * sa, cb])
        return e_l, e_a, e_b, cb, sb

    def capsule(self, y):
        """The capsule's position and velocity relative to the mother, in the orbital frame."""
        e_l, e_a, e_b, cb, _sb = self._frame(y[1], y[9])
        length, length_rate = y[3], y[4]
        pos = -length * e_l
        vel = -length_rate * e_l - length * (y[2] * cb * e_a + y[10] * e_b)
        return pos, vel

    def nodes(self, y):
        """(positions, velocities), (k + 2, 3) each: mother (0), inner nodes, capsule; relative
        to the mother in the orbital frame."""
        y = np.asarray(y, float)
        k = node_count(len(y))
        pos = np.zeros((k + 2, 3))
        vel = np.zeros((k + 2, 3))
        pos[1:k + 1] = y[FIXED:FIXED + 3 * k].reshape(k, 3)
        vel[1:k + 1] = y[FIXED + 3 * k:].reshape(k, 3)
        pos[k + 1], vel[k + 1] = self.capsule(y)
        return pos, vel

    def rest_lengths(self, y):
        """Unstretched length of each segment (reel's first), and d/dt of the first's is the
        reel rate."""
        k = node_count(len(y))
        lengths = np.full(k + 1, self.segment_length_m)
        lengths[0] = y[5] - k * self.segment_length_m
        return lengths

    def masses(self, y):
        """Mass of each node after the mother: inner nodes and the capsule [kg]."""
        rest = self.rest_lengths(y)
        m = 0.5 * self.rho * (rest[:-1] + rest[1:]) if len(rest) > 1 else np.zeros(0)
        return np.append(m, self.capsule_mass_kg + 0.5 * self.rho * rest[-1])

    def capsule_force_n(self, y, reel_rate: float):
        """The tether's pull on the capsule [N] (its segment's tension, toward the node next to
        it), in the orbital frame."""
        tension, unit, _ = self.segment_tensions(y, reel_rate)
        return -tension[-1] * unit[-1]

    def shape(self, y):
        """The tether's nodes (mother first, capsule last) in the orbital frame [m], (k+2, 3)."""
        return self.nodes(y)[0]

    # -- forces ----------------------------------------------------------------------------
    def _gravity(self, pos, axis=POLAR_Z):
        """Gravity at the points pos (n, 3) of the orbital frame, the polar axis axis there."""
        return np.stack(gravity_mps2(pos[:, 0], pos[:, 1], pos[:, 2], self._mu, self._j2, axis),
                        axis=1)

    def segment_tensions(self, y, reel_rate: float, pos=None, vel=None):
        """(tension of each segment [N], unit vectors from each segment's inner end to its
        outer end, the segments' lengths)."""
        if pos is None:
            pos, vel = self.nodes(y)
        d = pos[1:] - pos[:-1]
        dv = vel[1:] - vel[:-1]
        length = np.sqrt(np.einsum("ij,ij->i", d, d))
        unit = d / length[:, None]
        rate = np.einsum("ij,ij->i", unit, dv)
        rest = self.rest_lengths(y)
        rest_rate = np.zeros_like(rest)
        rest_rate[0] = reel_rate
        tension = (self.stiffness_n * (length - rest) / rest
                   + self.damping_n_s * (rate * rest - length * rest_rate) / (rest * rest))
        tension = np.where((length > rest) & (tension > 0.0), tension, 0.0)
        return tension, unit, length

    def derivatives(self, y, reel_rate: float):
        """dy/dt (the compiled kernel; derivatives_numpy without numba)."""
        if beads_rhs is None:
            return self.derivatives_numpy(y, reel_rate)
        return beads_rhs(np.asarray(y, float), float(reel_rate), self.segment_length_m,
                         self.rho, self.stiffness_n, self.damping_n_s, self.capsule_mass_kg,
                         self._mu, self._j2k, self._inv_mm, self._plane_args())

    def derivatives_numpy(self, y, reel_rate: float):
        """dy/dt, vectorised over the nodes: the readable form of the equations."""
        y = np.asarray(y, float)
        k = node_count(len(y))
        alpha, alpha_rate, length, length_rate = y[1], y[2], y[3], y[4]
        r, r_dot, h, beta, beta_rate = y[6], y[7], y[8], y[9], y[10]
        pos, vel = self.nodes(y)
        tension, unit, _ = self.segment_tensions(y, reel_rate, pos, vel)
        force = np.zeros_like(pos)  # on each node, tension only
        pull = tension[:, None] * unit
        force[:-1] += pull
        force[1:] -= pull
        # the mother (polar, in its orbit plane)
        w = h / (r * r)
        axis = self.polar_axis(y[0])
        g_m = self._gravity(np.array([[r, 0.0, 0.0]]), axis)[0]
        a_m = g_m + force[0] * self._inv_mm
        r_ddot = r * w * w + a_m[0]
        h_dot = r * a_m[1]
        w_dot = (h_dot - 2.0 * r * r_dot * w) / (r * r)
        # every other node: inertial acceleration relative to the mother, then the frame's terms
        inertial = pos[1:].copy()
        inertial[:, 0] += r
        masses = self.masses(y)
        acc = self._gravity(inertial, axis) - a_m + force[1:] / masses[:, None]
        if self.rho > 0.0 and reel_rate != 0.0:  # the first node gains material from the reel
            v_in = vel[1] + w * np.array([-pos[1, 1], pos[1, 0], 0.0])
            acc[0] -= 0.5 * self.rho * reel_rate * v_in / masses[0]
        p, v = pos[1:], vel[1:]
        acc[:, 0] += 2.0 * w * v[:, 1] + w_dot * p[:, 1] + w * w * p[:, 0]
        acc[:, 1] += -2.0 * w * v[:, 0] - w_dot * p[:, 0] + w * w * p[:, 1]
        # the capsule: s = -rho = l e_l in spherical coordinates
        s_ddot = -acc[-1]
        e_l, e_a, e_b, cb, sb = self._frame(alpha, beta)
        length_ddot = s_ddot @ e_l + length * (beta_rate**2 + alpha_rate**2 * cb * cb)
        alpha_ddot = (s_ddot @ e_a - 2.0 * length_rate * alpha_rate * cb
                      + 2.0 * length * alpha_rate * beta_rate * sb) / (length * cb)
        beta_ddot = (s_ddot @ e_b - 2.0 * length_rate * beta_rate
                     - length * alpha_rate**2 * sb * cb) / length
        out = np.empty_like(y)
        out[:FIXED] = (w, alpha_rate, alpha_ddot, length_rate, length_ddot, reel_rate, r_dot,
                       r_ddot, h_dot, beta_rate, beta_ddot)
        out[FIXED:FIXED + 3 * k] = y[FIXED + 3 * k:]
        out[FIXED + 3 * k:] = acc[:-1].ravel()
        return out

    # -- fixed-step integration (simulate's and the plant's) ---------------------------------
    def fastest_modes(self, y) -> tuple[float, float]:
        """(rate [1/s], omega [rad/s]): upper bounds of the chain's fastest overdamped and
        elastic modes, which set the RK4 step (rk4_substep_s). At a node of mass m between
        segments of stiffness k = EA / L and damping c = C / L,

            omega = 2 sqrt((k_a + k_b) / m),    rate = 2 (c_a + c_b) / m,

        taken at the worst node (the largest (1 / L_a + 1 / L_b) / m: the first node, next to
        the reel's segment of ls / 2 to 2 ls, an inner node, or the capsule). On a straight
        chain's inner node (k_seg = EA N / L, m_node = rho L / N) omega = 2 sqrt(2 k_seg /
        m_node), sqrt(2) above the uniform chain's largest 2 sqrt(k_seg / m_node); the rate is
        Gershgorin's bound on M^-1 C. Both are 1 to 2 times the straight chain's eigenvalues
        of M^-1 K (its square root) and M^-1 C (test_core_beads, with numpy's eigvals)."""
        k = node_count(len(y))
        ls, rho = self.segment_length_m, self.rho
        l1 = y[5] - k * ls
        if k:  # (sum of 1 / L of a node's segments) / its mass: the first, inner and last nodes
            worst = max((1.0 / l1 + 1.0 / ls) / (0.5 * rho * (l1 + ls)) if rho > 0 else math.inf,
                        2.0 / (rho * ls * ls) if k > 1 else 0.0,
                        1.0 / ls / (self.capsule_mass_kg + 0.5 * rho * ls))
        else:
            worst = 1.0 / l1 / (self.capsule_mass_kg + 0.5 * rho * l1)
        return 2.0 * self.damping_n_s * worst, 2.0 * math.sqrt(self.stiffness_n * worst)

    def rk4_substep_s(self, y) -> float:
        """The longest RK4 step: STABILITY_MARGIN x min(2.785 / rate, 2.828 / omega), RK4's
        stability limits on the negative real and the imaginary axis (fastest_modes)."""
        rate, omega = self.fastest_modes(y)
        return STABILITY_MARGIN * min(2.785 / rate if rate > 0.0 else math.inf, 2.828 / omega)

    def rk4_substeps(self, y, h: float) -> int:
        """RK4 steps for an interval h, each at most rk4_substep_s. Checked against the
        Jacobian's eigenvalues in test_core_beads."""
        return max(1, math.ceil(h / self.rk4_substep_s(y)))

    def _plane_args(self) -> tuple[float, float, float, float, float]:
        """The kernel's plane: (sin i, cos i, u0, theta0, du/dtheta) of OrbitPlane.axis."""
        p = self.plane if self._j2 and self.plane is not None else OrbitPlane(0.0)
        return (math.sin(p.inclination_rad), math.cos(p.inclination_rad), p.u0_rad,
                p.theta0_rad, 1.0 - math.cos(p.inclination_rad) * p.node_rate_per_rad)

    def _kernel_args(self):
        return (self.segment_length_m, self.rho, self.stiffness_n, self.damping_n_s,
                self.capsule_mass_kg, self._mu, self._j2k, self._inv_mm, self._plane_args())

    def _rk4(self, y, reel_rate: float, h: float, n: int):
        """n classical RK4 steps of h / n (the compiled kernel; the numpy form without numba)."""
        if beads_advance is not None:
            return beads_advance(y, float(reel_rate), float(h), n, *self._kernel_args())
        dt = h / n
        for _ in range(n):
            y = rk4_step(self.derivatives_numpy, y, dt, reel_rate)
        return y

    def substep_cost_s(self, y, substeps: int = CALIBRATION_SUBSTEPS) -> float:
        """Wall seconds per RK4 substep at the state y, measured on this machine: the best of
        three runs of `substeps` substeps of rk4_substep_s (after one to load the kernel)."""
        y = np.asarray(y, float)
        h = self.rk4_substep_s(y)
        self._rk4(y, 0.0, h, 1)
        best = math.inf
        for _ in range(3):
            start = time.perf_counter()
            self._rk4(y, 0.0, substeps * h, substeps)
            best = min(best, time.perf_counter() - start)
        return best / substeps

    def advance(self, y, reel_rate: float, h: float):
        """The state after h at a constant reel rate (RK4 in rk4_substeps steps), remeshed if
        the reel segment passed a set length on the way."""
        y = self._rk4(np.asarray(y, float), reel_rate, h, self.rk4_substeps(y, h))
        for observe in observers:
            observe(y)
        if not np.all(np.isfinite(y)):
            raise RuntimeError(f"beads: the state is not finite after a step of {h:g} s from "
                               f"true anomaly {y[0]:.6g} rad (integration failed)")
        return y

    def rk4_step(self, _f, y, reel_rate: float, h: float) -> list:
        """flight.plant's RK4 step (same signature as plant._rk4): advance, then remesh."""
        y = self.advance(y, reel_rate, h)
        if self.g_remesh(y) >= 0.0:
            y = self.remesh(y, reel_rate)
        return list(y)

    def exit_angle_rad(self, y) -> float:
        """The in-plane angle to the local vertical of the reel's segment (mother to the first
        node) [rad]: what the deployer's exit-angle sensor reads on this tether (core.sensors;
        the planar models' bow from the chord's shortening is for a tether with no shape). A
        taut chain bows a little under its own mass and the payout's Coriolis force, so its
        chord is shorter than its rest length while taut: that formula would step by twice the
        bow at every turning point."""
        pos, _vel = self.nodes(y)
        return math.atan2(-pos[1, 1], -pos[1, 0])

    # -- the interface of the other models ----------------------------------------------------
    def mother_kinematics(self, y):
        return y[6], y[7], y[8] / (y[6] * y[6])

    def tension_n(self, y, reel_rate: float, reel_accel: float) -> float:
        """The tension at the reel (segment 1) [N]."""
        if reel_tension is not None:
            return reel_tension(np.asarray(y, float), float(reel_rate), self.segment_length_m,
                                self.stiffness_n, self.damping_n_s)
        return float(self.segment_tensions(y, reel_rate)[0][0])

    def initial_state(self, theta0: float, alpha0: float, alpha_rate0: float, reel_length: float):
        """The mother on its orbit; the tether straight along (alpha0, the out-of-plane angle),
        stretched uniformly to the linearised model's quasi-static length for the capsule plus
        half the tether, turning with (alpha_rate0, the out-of-plane rate) as a rigid rod."""
        from .models import Tether

        ls = self.segment_length_m
        k = max(0, int(math.floor(reel_length / ls + 1e-9)) - 1)
        r, r_dot, h = mother_initial_state(self.orbit, theta0, self._j2, self.plane)
        w = h / (r * r)
        mass = self.capsule_mass_kg + 0.5 * self.rho * reel_length
        length = quasi_static_length_m(Tether(self.stiffness_n, self.damping_n_s), mass,
                                       self._mu / r**3, w, alpha0, reel_length)
        beta, beta_rate = self.out_of_plane_rad, self.out_of_plane_rate_rad_s
        head = [theta0, alpha0, alpha_rate0, length, 0.0, reel_length, r, r_dot, h, beta,
                beta_rate]
        e_l, e_a, e_b, cb, _ = self._frame(alpha0, beta)
        rest_from_reel = reel_length - k * ls + ls * np.arange(k)  # unstretched, to each node
        s = length * rest_from_reel / reel_length
        pos = -s[:, None] * e_l
        vel = -s[:, None] * (alpha_rate0 * cb * e_a + beta_rate * e_b)
        return head + list(pos.ravel()) + list(vel.ravel())

    # -- the mesh ------------------------------------------------------------------------------
    def g_remesh(self, y) -> float:
        """> 0 where the reel segment must be split or merged (simulate's event)."""
        k = node_count(len(y))
        l1 = (y[5] - k * self.segment_length_m) / self.segment_length_m
        return max(l1 - INSERT_AT, REMOVE_AT - l1) if k else l1 - INSERT_AT

    def momentum(self, y):
        """Inertial momentum of the tether and capsule plus the tether's share lumped at the
        mother [kg m/s], in the orbital frame's axes."""
        pos, vel = self.nodes(y)
        r, r_dot, w = self.mother_kinematics(y)
        v_m = np.array([r_dot, r * w, 0.0])
        v_in = v_m + vel + w * np.stack([-pos[:, 1], pos[:, 0], np.zeros(len(pos))], axis=1)
        m = np.concatenate([[0.5 * self.rho * self.rest_lengths(y)[0]], self.masses(y)])
        return m @ v_in

    def remesh(self, y, reel_rate: float = 0.0):
        """The state with a node inserted at the reel (l1 at 2 ls) or removed (l1 at ls / 2),
        the reel paying out at reel_rate [m/s]. An inserted node is the material point ls from
        the first node: x = (1 - xi / l1) x1 for the material label xi = ls, so its velocity is
        f v1 + (1 - f) reel_rate x1 / l1, f = 1 - ls / l1 (the payout's share: the material
        between the reel and the first node moves out with the payout; without it the new reel
        segment's strain rate steps by about -reel_rate / (2 ls), a tension step of C times
        that, which zeroes the tension for a step)."""
        y = np.asarray(y, float)
        k = node_count(len(y))
        ls = self.segment_length_m
        l1 = y[5] - k * ls
        pos, vel = self.nodes(y)
        inner_p, inner_v = pos[1:k + 1], vel[1:k + 1]
        # called where g_remesh reached 0: the nearer set length says which (an event's root
        # may lie a rounding error short of it)
        if l1 >= 0.5 * (INSERT_AT + REMOVE_AT) * ls:
            f = 1.0 - ls / l1  # along the reel segment from the mother to the first node
            inner_p = np.vstack([f * pos[1], inner_p])
            inner_v = np.vstack([f * vel[1] + (1.0 - f) * reel_rate * pos[1] / l1, inner_v])
            return np.concatenate([y[:FIXED], inner_p.ravel(), inner_v.ravel()])
        if k == 0:
            return y
        # remove the first node: the second is the same material point and keeps its velocity
        # (as an inserted node is the material point it interpolates). Conserving the three
        # lumps' momentum instead gave the second node the first node's relative momentum too,
        # about (1 + ls / (2 ls + l1)) times its velocity: on a reel-in at 3 m/s a strain-rate
        # step of about -1 m/s over 1.5 ls, C times that, which zeroed the reel's tension for a
        # step. The reel takes the removed lump's momentum, as it takes the material's.
        if k == 1:  # the second node is the capsule: its state is in the head, unchanged
            return y[:FIXED].copy()
        return np.concatenate([y[:FIXED], inner_p[1:].ravel(), inner_v[1:].ravel()])
