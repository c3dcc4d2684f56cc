"""The mission's rules as objects: each written once, driven by every integrator.

A rule is an object with
  condition(t, y, m)  a kernel on the state: a float for one mission (y a state vector), an
                      array for many (y a 2-D array, one row per state component, as
                      flight.batch holds them); written with the operators and the helpers
                      below (select, clip, maximum, absolute), which take a float or an array
                      alike (numpy's np.where, np.clip, ... on arrays; the same arithmetic on a
                      float, at a float's speed: flight.simulate evaluates them on every step);
  direction           +1: the rule fires where the condition rises through zero (- to +),
                      -1: where it falls through zero, 0: both (solve_ivp's event.direction);
  terminal            True: the integration stops at the event and starts again from the state
                      there (the dynamics change: hold, phase change) or ends (release, an end
                      status) (solve_ivp's event.terminal);
  transition(m, t, y) what the event does to the one mission state machine m
                      (mission.machine.MissionMachine): phase, hold and its record, armed,
                      released, turning points, end status.

The state vector y: y[0] the true anomaly [rad], y[1] alpha [rad], y[2] alpha_dot [rad/s],
y[m.reel] the reel length [m] (every model: core.models, core.inertial, core.beads). The rules'
parameters are the machine's attributes (m.target_amplitude_rad, m.lambda_m, ...), so a machine
of arrays (one value a mission) drives the same kernels (TURN, HOLD, RELEASE, OVER, REEL and
the laws take arrays; DEPLOYED and mission.outcome.ARM_PERIGEE, the perigee rule's arming, are
for one mission at a time: a vectorized integrator flies neither a deployment nor the perigee
rule). How an integrator drives them:
mission.machine (its module docstring).

The sampled forms (one sample at a time: the controller, the release logic, the plant, a bag)
are methods of the same objects (HOLD.reached, RELEASE.crossed, TURN.between, OVER.reached,
REEL.reached, DEPLOYED.reached): the condition's sign on a sample, or its change of sign
between two consecutive samples.

The reel-rate law is selectable by name (CONTROL_LAWS, control_law(name)): a law is an object
with rate_mps (the law and its clamp), clamped, accel_mps2 (its time derivative where it is
not clamped) and clamp_margin (the condition of its clamp, for an integrator that locates it).
"swing" is the paper's law (the default); another law is registered with register_control_law
and chosen by a config's control_law value (default "swing"), without touching an integrator.
A law that carries state between samples (sampled = True, e.g. mission.taut's taut_swing: its
jerk limit, its tension guard on the load cell) is not a function of the state: it gives
controller(cfg, machine), a sampled controller with SwingController's interface (its latch in
the MissionMachine machine) whose command takes SampledInputs as well, called at the control
period (the sampled loop, the controller node, flight.simulate's zero-order hold on model
beads); an integrator that cannot sample it refuses it (refuse_sampled_law: flight.simulate
on the other models; flight.batch flies only "swing"). A law without the attribute is not sampled.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..core import averaging
from ..core.deployment import static_target_m
from .librations import is_turning_point, librations_complete, turning_point_record

# -- float-or-array helpers (a Python float keeps a float's speed and bits) --------------------


_SCALARS = (float, int, bool, np.bool_)


def select(cond, a, b):
    """np.where(cond, a, b); for a scalar cond, a if cond else b."""
    if cond is True or cond is False:  # a machine's flag: first (simulate, every step)
        return a if cond else b
    if isinstance(cond, _SCALARS):
        return a if cond else b
    return np.where(cond, a, b)


def clip(x, lo, hi):
    """np.clip(x, lo, hi); for a float, the same comparisons."""
    if isinstance(x, _SCALARS) and isinstance(lo, _SCALARS):
        return hi if x > hi else lo if x < lo else x
    return np.clip(x, lo, hi)


def maximum(a, b):
    """np.maximum(a, b); for floats, max (the first of equals)."""
    if isinstance(a, _SCALARS) and isinstance(b, _SCALARS):
        return a if a >= b else b
    return np.maximum(a, b)


absolute = abs  # abs() is np.abs on an array (its __abs__)


# -- the amplitude estimate -------------------------------------------------------------------


class AmplitudeEstimate:
    """The amplitude estimate the rules use: the averaging theory's formula
    (core.averaging.amplitude_x, looked up there at each call: that is its one place)."""

    @staticmethod
    def x(alpha, alpha_rate, orbit_radius_m, mu):
        """sin^2 of the amplitude estimate (smooth through the target: the hold's event)."""
        return averaging.amplitude_x(alpha, alpha_rate, orbit_radius_m, mu)

    @staticmethod
    def rad(alpha, alpha_rate, orbit_radius_m, mu):
        """The amplitude estimate [rad]: asin(sqrt(x)), capped at pi/2."""
        return averaging.amplitude_estimate_rad(alpha, alpha_rate, orbit_radius_m, mu)


AMPLITUDE = AmplitudeEstimate()

# -- the reel-rate laws -----------------------------------------------------------------------


class SwingLaw:
    """The paper's swing law (eq. [1]): dl0/dt = -lambda alpha_dot, clamped to the reel's rate
    limit. Parameters from the machine (or any object with lambda_m, rate_limit_mps)."""

    name = "swing"

    @staticmethod
    def unclamped_mps(alpha_rate, lambda_m):
        return -lambda_m * alpha_rate

    def rate_mps(self, alpha_rate, lambda_m, rate_limit_mps):
        """Reel rate [m/s], positive pays out, clamped to +-rate_limit_mps (clip, written out
        for a float: flight.simulate evaluates it in every right-hand side)."""
        rate = -lambda_m * alpha_rate
        if isinstance(rate, float):
            return (rate_limit_mps if rate > rate_limit_mps else -rate_limit_mps
                    if rate < -rate_limit_mps else rate)
        # arrays: np.clip's numbers (its ufunc is max then min), without np.clip's wrappers
        # and in the new array rate (flight.batch evaluates it in every stage)
        return np.minimum(np.maximum(rate, -rate_limit_mps, out=rate), rate_limit_mps, out=rate)

    @staticmethod
    def clamped(reel_rate_mps, rate_limit_mps):
        """The law's rate is at its clamp (its derivative is then zero)."""
        return abs(reel_rate_mps) >= rate_limit_mps

    @staticmethod
    def accel_mps2(alpha_accel, lambda_m):
        """d(rate)/dt where the law is not clamped, from alpha_ddot."""
        return -lambda_m * alpha_accel

    def clamp_margin(self, alpha_rate, lambda_m, rate_limit_mps):
        """The clamp's condition: > 0 where the unclamped law exceeds the limit."""
        return absolute(self.unclamped_mps(alpha_rate, lambda_m)) - rate_limit_mps


class SampledInputs(NamedTuple):
    """One sample of what a sampled law reads (SI). tension_n: the load cell; beta, beta_rate:
    the out-of-plane angle and rate; None: not measured."""

    time_s: float
    alpha: float
    alpha_rate: float
    reel_length_m: float
    reel_rate_mps: float
    theta_dot: float
    n2: float
    tension_n: float | None = None
    beta: float | None = None
    beta_rate: float | None = None


CONTROL_LAWS: dict[str, object] = {"swing": SwingLaw()}
DEFAULT_CONTROL_LAW = "swing"


def register_control_law(law) -> None:
    """Add a reel-rate law (an object like SwingLaw, with a unique .name)."""
    CONTROL_LAWS[law.name] = law


def control_law(name: str | None = None):
    """The reel-rate law of that name (a config's control_law; None: the default)."""
    name = DEFAULT_CONTROL_LAW if name is None else name
    try:
        return CONTROL_LAWS[name]
    except KeyError:
        raise ValueError(f"control_law: unknown law {name!r} (known: "
                         f"{', '.join(sorted(CONTROL_LAWS))})") from None


def control_law_of(cfg):
    """The law a config chooses (its control_law value; "swing" where it has none)."""
    return control_law(getattr(cfg, "control_law", None))


def refuse_sampled_law(cfg, integrator: str) -> None:
    """ValueError (one line) if cfg's law is sampled (module docstring): integrator cannot fly it,
    and must not fly another law in its place."""
    law = control_law_of(cfg)
    if getattr(law, "sampled", False):
        raise ValueError(f"control_law: {law.name} is a sampled law (it carries state between "
                         f"control periods); {integrator} cannot fly it: use `tether-deployer "
                         f"mission`, `hil` or the sampled loop (flight.plant.run_sampled_mission)")


# -- the events -------------------------------------------------------------------------------


class Rule:
    name = ""
    direction = 1
    terminal = True

    def condition(self, t, y, m):  # pragma: no cover - every rule has its own
        raise NotImplementedError

    def transition(self, m, t, y) -> None:  # pragma: no cover
        raise NotImplementedError


class HoldLatch(Rule):
    """The hold latch: the amplitude estimate reaches the hold's threshold (the target); the
    reel then brakes to rest and holds, and (release_rule amplitude) the release is armed.
    condition on x = sin^2(amplitude), smooth up to the separatrix (the capped angle is not);
    reached() is the sampled form on the amplitude [rad]; at the start a mission within
    START_MARGIN_RAD of the threshold holds at once."""

    name = "hold"
    START_MARGIN_RAD = 1e-9

    @staticmethod
    def threshold_rad(target_amplitude_rad):
        """Where the latch closes: the target amplitude."""
        return target_amplitude_rad

    def threshold_x(self, target_amplitude_rad):
        return math.sin(self.threshold_rad(target_amplitude_rad)) ** 2

    def condition(self, t, y, m):
        # the formula's one place: core.averaging.amplitude_x (what AMPLITUDE.x calls)
        return select(m.pump, averaging.amplitude_x(y[1], y[2], m.radius_of(y), m.mu) - m.hold_x,
                      -1.0)

    def reached(self, amplitude_rad, target_amplitude_rad):
        return amplitude_rad >= self.threshold_rad(target_amplitude_rad)

    def reached_at_start(self, amplitude_rad, target_amplitude_rad):
        return amplitude_rad >= self.threshold_rad(target_amplitude_rad) - self.START_MARGIN_RAD

    def transition(self, m, t, y) -> None:
        m.enter_hold(t, y)


class ReleaseCrossing(Rule):
    """The release: once armed, the crossing of the local vertical (alpha rising through
    CROSSING_RAD) with alpha_dot > 0. A rate condition is not in the event's condition: it would
    make a turning point above the vertical look like a crossing (g jumping from -1 to alpha >
    0); a rise of alpha has alpha_dot >= 0. crossed() is the sampled form."""

    name = "release"
    CROSSING_RAD = 0.0

    def condition(self, t, y, m):
        return select(m.armed, y[1] - self.CROSSING_RAD, -1.0)

    def crossed(self, alpha_before, alpha_after, alpha_rate):
        c = self.CROSSING_RAD
        return (alpha_before < c) & (c <= alpha_after) & (alpha_rate > 0.0)

    def transition(self, m, t, y) -> None:
        m.release_at(t, y)


class TurningPoint(Rule):
    """A turning point of the libration: alpha_dot through zero, both ways (not terminal)."""

    name = "turn"
    direction = 0
    terminal = False

    def condition(self, t, y, m):
        return y[2]

    def between(self, rate_before, rate_after):
        return is_turning_point(rate_before, rate_after)

    def transition(self, m, t, y) -> None:
        m.turning_point(t, y)


class ArmAfterLibrations:
    """Arming after release_after_librations complete librations of the final phase (0: off)."""

    name = "arm_librations"

    def reached(self, turning_points, librations):
        return librations_complete(turning_points, librations)


HALF_PI = 0.5 * math.pi  # |alpha| from here: over the top


class OverTheTop(Rule):
    """End: |alpha| reaches pi/2 (the tether goes over the top)."""

    name = "over"

    def condition(self, t, y, m):
        return abs(y[1]) - HALF_PI

    def reached(self, alpha):
        return abs(alpha) >= HALF_PI

    def transition(self, m, t, y) -> None:
        m.end(STATUS_OVER_THE_TOP)


class ReelLimit(Rule):
    """End: the reel length reaches a limit."""

    name = "reel"

    def condition(self, t, y, m):
        reel = y[m.reel]
        return maximum(m.reel_length_min_m - reel, reel - m.reel_length_max_m)

    def reached(self, reel_length_m, reel_length_min_m, reel_length_max_m):
        return not (reel_length_min_m < reel_length_m < reel_length_max_m)

    def transition(self, m, t, y) -> None:
        m.end(STATUS_REEL_LIMIT)


class DeploymentHandover(Rule):
    """The deployment's phase changes: the static law's end (dynamic: the brake stage's start)
    at static_target_m - handover_length_m, the brake stage's end at initial_length_m -
    handover_length_m; the hand-over into the reel-rate law follows (mission.phases)."""

    name = "deployed"

    @staticmethod
    def threshold_m(cfg, stage: str):
        """Reel length where the stage ends (stage 'static' or 'brake')."""
        end = static_target_m(cfg) if stage == "static" else cfg.initial_length_m
        return end - cfg.handover_length_m

    def condition(self, t, y, m):
        if m.stage is None:
            return -1.0
        return y[m.reel] - m.stage_end_m

    def reached(self, cfg, stage: str, reel_length_m):
        """The sampled form: the first sample at or past the threshold."""
        return not reel_length_m < self.threshold_m(cfg, stage)

    def transition(self, m, t, y) -> None:
        m.stage_done(t, y)


class TimeLimit:
    """End: the mission's time limit (time_limit_orbits periods)."""

    name = "time_limit"

    @staticmethod
    def limit_s(cfg):
        return cfg.time_limit_orbits * cfg.orbit.period_s

    @staticmethod
    def reached(t, limit_s):
        """limit_s: limit_s(cfg), computed once."""
        return t >= limit_s


HOLD = HoldLatch()
RELEASE = ReleaseCrossing()
TURN = TurningPoint()
ARM_LIBRATIONS = ArmAfterLibrations()
OVER = OverTheTop()
REEL = ReelLimit()
DEPLOYED = DeploymentHandover()
TIME_LIMIT = TimeLimit()

# -- the end statuses (one place for their names) ---------------------------------------------
STATUS_RUNNING = "running"
STATUS_RELEASED = "released"
STATUS_TIME_LIMIT = "time_limit"
STATUS_OVER_THE_TOP = "over_the_top"
STATUS_REEL_LIMIT = "reel_limit"
STATUS_INVALID_STATE = "invalid_state"  # core.invariants: a state no reel or tether can be in
STATUS_INCOMPLETE = "incomplete"  # a bag (bag.mission) that ends before any end of the mission

__all__ = [
    "AMPLITUDE", "ARM_LIBRATIONS", "CONTROL_LAWS", "DEPLOYED", "HALF_PI", "HOLD",
    "OVER", "REEL", "RELEASE", "STATUS_INCOMPLETE", "STATUS_INVALID_STATE",
    "STATUS_OVER_THE_TOP", "STATUS_REEL_LIMIT", "STATUS_RELEASED", "STATUS_RUNNING",
    "STATUS_TIME_LIMIT", "SampledInputs", "TIME_LIMIT", "TURN", "SwingLaw", "absolute", "clip",
    "control_law", "control_law_of", "maximum", "refuse_sampled_law", "register_control_law",
    "select", "turning_point_record",
]
