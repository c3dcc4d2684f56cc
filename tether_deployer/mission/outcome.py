"""The release rule that holds on eccentric orbits: arm on the predicted outcome.

release_rule "amplitude" (mission.swing.hold_reached) arms when the energy estimate of the
amplitude reaches the target. On an eccentric orbit the orbit forces the libration and the
mother's radius and speed at the release vary around the orbit, so the amplitude no longer says
where the capsule will go. release_rule "perigee" arms when a release at the next vertical
crossing, with the reel held from now, is predicted (core.prediction, from the state seen and the
mother's orbit) to bring the capsule's two-body perigee to target_perigee_altitude_m or lower,
from a release point above the entry interface.
The reel still holds at target_amplitude_deg (so that pumping stops short of going over the
top); a hold without the perigee reached waits, and the release arms at the first crossing
that gives it.

The prediction is a propagation (about a millisecond), so the sampled loops evaluate it every
perigee_prediction_period_s and keep the verdict in between; flight.simulate evaluates it as an
event on its own steps (ARM_PERIGEE below: a rule object as mission.rules describes them).

release_rule "perigee" aims (issue 22): the reel holds once a crossing within one orbit of the
prediction (reel held from now) reaches the target; the release then arms only at the crossing
whose predicted perigee is NEAREST the target among those ahead (perigee_choice), not at the
first past it. release_rule "landing" (LandingRule) predicts the landing of a release at each
crossing ahead (the coast and the descent, core.descent.deliver: descend_batch on all of them
at once) and steers with what the mission can change: while pumping it stops at the amplitude
whose landing reaches the target's downrange (the signed along-track miss through zero, the
target within target_reach_m), and once held it arms at the crossing whose landing is nearest.
Both are one object (Aim: update/hold on samples, decide for flight.simulate's event
ARM_PERIGEE), built by outcome_rule(cfg).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..core.constants import EARTH_RADIUS_M, ENTRY_INTERFACE_ALTITUDE_M
from ..core.prediction import crossings_ahead, predicted_release, release_at_crossing
from .rules import HOLD, Rule


def perigee_reached(perigee_altitude_m: float, target_perigee_altitude_m: float) -> bool:
    """The perigee rule's condition: the predicted perigee is at the target or lower."""
    return perigee_altitude_m <= target_perigee_altitude_m


def predicted_perigee_altitude_m(orbit, theta, alpha, alpha_rate, length) -> float:
    """The perigee altitude of a release at the next crossing; +inf when there is no crossing
    ahead, or when the capsule would be cut loose below the entry interface (inside the
    atmosphere already: no entry to speak of, core.entry)."""
    outcome = predicted_release(orbit, theta, alpha, alpha_rate, length)
    if outcome is None:
        return math.inf
    if math.hypot(*outcome.position_m[:2]) <= EARTH_RADIUS_M + ENTRY_INTERFACE_ALTITUDE_M:
        return math.inf
    return outcome.perigee_altitude_m


#: How far ahead the aiming rules look for the crossing to release at [orbits] (three to four
#: crossings: on config/eccentric.yaml the held libration's perigee varies by 130 km from one
#: crossing to the next with the orbit's forcing).
AIM_HORIZON_ORBITS = 2.0


def rest_length_m(length_m: float, reel_rate_mps: float, accel_max_mps2: float) -> float:
    """The tether length where a reel braking now at its limit comes to rest (what a hold from
    now predicts with: the reel does not stop at once)."""
    return length_m + reel_rate_mps * abs(reel_rate_mps) / (2.0 * accel_max_mps2)


def crossing_perigee_m(orbit, crossing, length) -> float:
    """The perigee altitude of a release at one crossing (reel held); +inf below the interface."""
    outcome = release_at_crossing(orbit, crossing, length)
    if math.hypot(*outcome.position_m[:2]) <= EARTH_RADIUS_M + ENTRY_INTERFACE_ALTITUDE_M:
        return math.inf
    return outcome.perigee_altitude_m


#: The landing rule's descent: descend_batch's steps x4 (0.06 km from x1 on the default mission
#: at a tenth of the cost); the sensitivity's steps (a relative rate, a time [s], a length [m]:
#: the reel moves on while pumping, about 1 m/s, and the along-track miss by ~0.3 km per m);
#: the rate's relative change within which the sensitivity is used, and the crossings' time
#: apart within which two predictions are of the same crossing [s].
LANDING_STEP_SCALE = 4.0
SENS_RATE = 1e-3
SENS_TIME_S = 10.0
SENS_LENGTH_M = 10.0
SENS_VALID = 0.01
SAME_CROSSING_S = 200.0
#: Within this along-track miss the landing rule predicts at every call (continuous time: the
#: hold's event is located on it), beyond it keeps its verdict for period_s [m].
NEAR_M = 500e3
#: Within this along-track miss the sensitivity is used only about a crossing within REFINE_S of
#: the one predicted [m, s]: linearised about a crossing 47 s away, the along-track miss at the
#: hold was 22 km off the full prediction's (the sampled loop on config/landing.yaml).
REFINE_M = 50e3
REFINE_S = 2.0

#: Predictions this close count as equal: the earlier crossing is taken [m].
AIM_TIE_M = 100.0
#: The fastest the next crossing's along-track miss moves while pumping [m/s] (config/landing.yaml:
#: 5.6 km/s as the hold nears, 18 km/s at most on one crossing): the sampled loops evaluate the
#: landing rule again within |along| / ALONG_RATE_MAX_MPS (at most period_s, at least every
#: sample), so that the hold is taken on the sample after the along-track miss passes zero as
#: flight.simulate's event locates it, at a few evaluations per approach.
ALONG_RATE_MAX_MPS = 20e3


def nearest_index(values, target: float) -> int | None:
    """Index of the finite value nearest target (the earliest within AIM_TIE_M of the
    nearest), None if none is finite."""
    gaps = [abs(v - target) if math.isfinite(v) else math.inf for v in values]
    best = min(gaps, default=math.inf)
    if not math.isfinite(best):
        return None
    return next(k for k, g in enumerate(gaps) if g <= best + AIM_TIE_M)


@dataclass(frozen=True)
class Decision:
    """What an aiming rule says at a state: hold (stop pumping now), arm (release at the next
    crossing), the prediction of the chosen release (perigee altitude [m] or miss [m]) and
    whether the target is in reach."""

    hold: bool
    arm: bool
    predicted: float
    in_reach: bool
    crossings: int = 0  # crossings ahead in the prediction
    margin: float | None = None  # landing, pumping: continuous, rises through 0 where it holds


def perigee_choice(orbit, target_m, theta, alpha, alpha_rate, length,
                   horizon_s: float | None = None) -> Decision:
    """release_rule perigee at one state: the perigees of the crossings within AIM_HORIZON_ORBITS
    (reel held); hold if one reaches the target, arm if the next one is the nearest to it."""
    horizon = AIM_HORIZON_ORBITS * orbit.period_s if horizon_s is None else horizon_s
    ahead = crossings_ahead(orbit, theta, alpha, alpha_rate, length, horizon)
    perigees = [crossing_perigee_m(orbit, c, length) for c in ahead]
    hold = any(perigee_reached(p, target_m) for p in perigees)
    nearest = nearest_index(perigees, target_m)
    predicted = perigees[nearest] if nearest is not None else math.inf
    return Decision(hold, hold and nearest == 0, predicted, hold, len(perigees))


@dataclass(kw_only=True)
class Aim:
    """An aiming release rule on samples and in continuous time: decide() at a state, update()
    every period_s (the verdict kept in between), hold() the controller's hold. The state's
    fields are keyword-only (each rule's own parameters come first)."""

    last_time_s: float | None = None
    decision: Decision | None = None
    held: bool = False  # the rule has stopped the pumping (latched)
    armed: bool = False
    first: Decision | None = None  # the prediction before the mission (its first)
    at_arm: Decision | None = None  # the prediction when it armed
    at_release: Decision | None = None  # the prediction from the release's own state
    raw: Decision | None = None  # the last decision before the half-swing gate
    due_s: float = -math.inf  # the sampled loops' next evaluation (revisit_s)
    reel_accel_max_mps2: float = math.inf  # the reel's braking limit (length_for)

    def decide(self, time_s, theta, alpha, alpha_rate, length, pumping) -> Decision:
        raise NotImplementedError

    def evaluate(self, time_s, theta, alpha, alpha_rate, length, pumping=True) -> Decision:
        d = self.raw = self.decide(time_s, theta, alpha, alpha_rate, length, pumping)
        if d.arm and alpha >= 0.0:
            # arms on the half swing before the chosen crossing only: a verdict that changes as
            # a crossing passes (the next one becomes the chosen) must not arm at that crossing
            d = replace(d, arm=False)
        self.decision = d
        if self.first is None:
            self.first = d
        return d

    def arms(self, time_s, theta, alpha, alpha_rate, length) -> None:
        """The rule has armed at this state (the integrator's event, the sampled loop's first
        armed sample): its prediction there is the one reported."""
        if self.at_arm is None:
            self.at_arm = self.raw
            self.note_arm(time_s, theta, alpha, alpha_rate, length)

    def length_for(self, length_m, reel_length_m, reel_rate_mps, accel_max_mps2) -> float:
        """The length a sampled loop predicts with: the reel's (the perigee rule's)."""
        return reel_length_m

    def note_arm(self, time_s, theta, alpha, alpha_rate, length) -> None:
        """What a rule records of its prediction at the arming (the landing rule: the landing)."""

    def note_release(self, record: dict) -> None:
        """What a rule records of the release it armed for (a release record: flight.simulate's
        release_record, the plant's): the landing rule's prediction from that state."""

    def revisit_s(self, d: Decision) -> float:
        """How long the sampled loops keep a verdict: period_s (the landing rule: less while
        its hold is near)."""
        return self.period_s

    def update(self, time_s, theta, alpha, alpha_rate, length) -> bool:
        """True while the release should be armed (evaluated every revisit_s, the verdict kept
        in between)."""
        if self.last_time_s is None or time_s >= self.due_s - 1e-9:
            self.last_time_s = time_s
            d = self.evaluate(time_s, theta, alpha, alpha_rate, length, not self.held)
            self.held = self.held or d.hold or d.arm
            self.armed = d.arm
            self.due_s = time_s + self.revisit_s(d)
            if d.arm:
                self.arms(time_s, theta, alpha, alpha_rate, length)
        return self.armed

    def sample(self, time_s, theta, alpha, alpha_rate, amplitude_rad, length_m, reel_length_m,
               reel_rate_mps) -> tuple[bool, bool]:
        """One accepted sample of the sampled loops (flight.plant.run_sampled_mission, the
        controller and the release logic: each calls this, with what the plant's state says):
        (armed, hold): update() on the length length_for takes, then hold()."""
        length = self.length_for(length_m, reel_length_m, reel_rate_mps,
                                 self.reel_accel_max_mps2)
        armed = self.update(time_s, theta, alpha, alpha_rate, length)
        return armed, self.hold(amplitude_rad)

    def hold(self, amplitude_rad: float) -> bool:
        """The controller's hold: held by the rule, or at the amplitude cap."""
        if HOLD.reached(amplitude_rad, self.target_amplitude_rad):
            self.held = True
        return self.held or self.armed

    def report(self) -> dict:
        """The summary's guidance entry (km at the human edge)."""
        def miss(d):
            return None if d is None or not math.isfinite(d.predicted) else d.predicted / 1e3
        return {"rule": self.name, "predicted_before_km": miss(self.first),
                "predicted_at_arm_km": miss(self.at_arm),
                "predicted_at_release_km": miss(self.at_release),
                "in_reach": bool(self.at_arm.in_reach if self.at_arm else
                                 self.first.in_reach if self.first else False)}


@dataclass
class PerigeeRule(Aim):
    """release_rule perigee: the crossing whose predicted perigee is nearest the target."""

    orbit: object
    target_perigee_altitude_m: float
    target_amplitude_rad: float
    period_s: float = 10.0
    name = "perigee"

    @classmethod
    def from_config(cls, cfg) -> PerigeeRule | None:
        if cfg.release_rule != cls.name:
            return None
        return cls(cfg.orbit, cfg.target_perigee_altitude_m, cfg.target_amplitude_rad,
                   cfg.perigee_prediction_period_s,
                   reel_accel_max_mps2=cfg.reel_accel_max_mps2)

    @property
    def predicted_m(self) -> float:
        return self.decision.predicted if self.decision else math.inf

    def decide(self, time_s, theta, alpha, alpha_rate, length, pumping) -> Decision:
        return perigee_choice(self.orbit, self.target_perigee_altitude_m, theta, alpha,
                              alpha_rate, length)


def target_unit_vector(latitude_deg: float, longitude_deg: float) -> np.ndarray:
    """The Earth-fixed unit vector of a geodetic point (on the WGS-84 ellipsoid's surface)."""
    from ..core.constants import EARTH_FLATTENING

    e2 = EARTH_FLATTENING * (2.0 - EARTH_FLATTENING)
    lat_c = math.atan((1.0 - e2) * math.tan(math.radians(latitude_deg)))
    lon = math.radians(longitude_deg)
    return np.array([math.cos(lat_c) * math.cos(lon), math.cos(lat_c) * math.sin(lon),
                     math.sin(lat_c)])


def great_circle_m(lat1_deg, lon1_deg, lat2_deg, lon2_deg):
    """Distance on the sphere of EARTH_RADIUS_M between geodetic points (arrays or floats)."""
    p1, l1, p2, l2 = (np.radians(v) for v in (lat1_deg, lon1_deg, lat2_deg, lon2_deg))
    a = np.sin(0.5 * (p2 - p1)) ** 2 + np.cos(p1) * np.cos(p2) * np.sin(0.5 * (l2 - l1)) ** 2
    return 2.0 * EARTH_RADIUS_M * np.arcsin(np.sqrt(np.clip(a, 0.0, 1.0)))


def predict_landings(configs, releases, target_latitude_deg, target_longitude_deg) -> dict:
    """The predicted landings of releases (core.descent.Release, one config each) for the
    landing rule, all at once (core.descent.deliver: start_batch and descend_batch at
    LANDING_STEP_SCALE): arrays lat, lon, miss_m (to the target; inf where it does not land),
    along_m (the target's downrange minus the landing's, both from the point below the release
    along its ground track: core.descent.ranges_m), track_m (their crossranges apart: how far
    off the target's track line the landing is)."""
    from ..core.descent import deliver, ranges_m, start_batch

    n = len(releases)
    out = {"lat": np.full(n, np.nan), "lon": np.full(n, np.nan),
           "miss_m": np.full(n, np.inf), "along_m": np.full(n, np.nan),
           "track_m": np.full(n, np.inf)}
    if not n:
        return out
    got = deliver(configs, releases, LANDING_STEP_SCALE)
    out["lat"], out["lon"] = got["landing_latitude_deg"], got["landing_longitude_deg"]
    miss = great_circle_m(out["lat"], out["lon"], target_latitude_deg, target_longitude_deg)
    out["miss_m"] = np.where(np.isfinite(miss), miss, np.inf)
    start = start_batch(releases, configs[0].orbit.mu_m3_s2)
    target = target_unit_vector(target_latitude_deg, target_longitude_deg)
    down_t, cross_t = ranges_m(start["release_position_m"], start["release_velocity_mps"],
                               np.repeat(target[:, None], n, axis=1))
    with np.errstate(invalid="ignore"):
        out["along_m"] = np.where(np.isfinite(got["downrange_m"]), down_t - got["downrange_m"],
                                   np.nan)
        track = np.abs(cross_t - got["crossrange_m"])
    out["track_m"] = np.where(np.isfinite(track), track, np.inf)
    return out


#: The landing rule's second way to stop pumping (issue 22's late librations): the next
#: crossing passes within target_reach_m of the target across the track, but its along-track
#: miss never reaches zero (a low initial amplitude: the pumping goes on to the cap and the
#: window passes): the rule holds when that crossing's predicted miss has risen TURN_M above
#: the least it has predicted for it, that least beyond reach (the zero was not met) and
#: within TURN_WITHIN_M (a window that comes near the target, not one a libration early) [m].
TURN_M = 50e3
TURN_WITHIN_M = 2000e3
#: The along-track miss counts within a quarter of the Earth's circumference only: further, the
#: target's downrange passes the antipode, where ranges_m's arctan2 turns by a whole circle
#: and the signed miss would jump through zero without the landing passing the target [m].
ALONG_WITHIN_M = 0.5 * math.pi * EARTH_RADIUS_M
#: landing_ahead_batch flies no descent for a release whose ground track passes the target
#: further than this (the landing lies within some 1,000 km of the track line: landing_margin
#: is below zero there either way) [m].
TRACK_FILTER_M = 3000e3


def landing_margin(along_m, miss_m, sign, least_miss_m, reach_m, track_m):
    """The landing rule's margin while pumping [km] (floats or arrays: LandingRule and
    flight.batch): rises through zero where the rule holds for the next crossing. Either the
    signed along-track miss through zero (sign: its sign at the crossing's first prediction;
    more amplitude shortens the range, but the swing law moves the crossing back and forth, so
    either way) with the miss's cross-track remainder within reach_m (and the along-track miss
    within ALONG_WITHIN_M); or, where the landing
    lies within reach_m of the target's track line (track_m: their crossranges apart) and the
    least miss predicted for this crossing (least_miss_m) is beyond reach_m but within
    TURN_WITHIN_M, the predicted miss risen TURN_M above that least (the along-track miss is
    past its nearest to zero: more pumping moves it away, then the window passes). -1
    where the crossing cannot be reached (no landing, or off the target in both ways)."""
    with np.errstate(invalid="ignore"):
        remainder = np.sqrt(np.maximum(np.square(miss_m) - np.square(along_m), 0.0))
        finite = np.isfinite(along_m)
        zero = np.where(finite & (remainder <= reach_m) & (np.abs(along_m) <= ALONG_WITHIN_M),
                        -sign * along_m / 1e3, -1.0)
        turned = np.where(finite & (track_m <= reach_m) & (least_miss_m > reach_m)
                          & (least_miss_m <= TURN_WITHIN_M),
                          (miss_m - least_miss_m - TURN_M) / 1e3, -1.0)
        # the along-track branch wherever the fallback has not fired: its zero is located on
        # the same function as without the fallback
        margin = np.where(turned >= 0.0, turned, zero)
    return float(margin) if np.ndim(margin) == 0 else margin


def landing_ahead_batch(configs, time_s, theta, alpha, alpha_rate, length, reel_rate_mps,
                        count: int = 1, near_only: bool = False) -> dict:
    """The landing rule's prediction for many states at once (flight.batch): the next count
    crossings of each (core.prediction.crossings_batch: the reel braking from reel_rate_mps to
    rest at its configs' reel_accel_max_mps2, then held, within AIM_HORIZON_ORBITS) and their
    landings (predict_landings, each config's target): arrays crossing_s (mission time), and
    predict_landings' columns, each of shape (count, n). near_only: no descent (no landing:
    along_m NaN) for a release whose ground track passes the target further than
    TRACK_FILTER_M (the conic's release state alone, core.descent.start_batch)."""
    from ..core.descent import Release
    from ..core.prediction import crossings_batch

    n = len(configs)
    orbits = [c.orbit for c in configs]
    col = np.array
    e = col([o.eccentricity for o in orbits])
    p = col([o.semi_latus_rectum_m for o in orbits])
    h = col([o.angular_momentum_m2_s for o in orbits])
    horizon = AIM_HORIZON_ORBITS * col([o.period_s for o in orbits])
    decel = col([c.reel_accel_max_mps2 for c in configs])
    dt, th_c, rate_c, rest = crossings_batch(e, p, h, orbits[0].mu_m3_s2, theta, alpha,
                                             alpha_rate, length, reel_rate_mps, decel, horizon,
                                             count)
    out = {"crossing_s": np.asarray(time_s) + dt}
    keys = ("lat", "lon", "miss_m", "along_m", "track_m")
    for key in keys:
        out[key] = np.full((count, n), np.inf if key in ("miss_m", "track_m") else np.nan)
    k_i, j_i = np.nonzero(np.isfinite(dt))
    if not k_i.size:
        return out
    t_rel = out["crossing_s"]
    releases = [Release.of(configs[j], float(t_rel[k, j]), float(th_c[k, j]), 0.0,
                           float(rate_c[k, j]), float(rest[j]), 0.0)
                for k, j in zip(k_i.tolist(), j_i.tolist(), strict=True)]
    cfgs = [configs[j] for j in j_i.tolist()]
    if near_only:
        from ..core.descent import ranges_m, start_batch

        start = start_batch(releases, orbits[0].mu_m3_s2)
        near = np.zeros(len(releases), bool)
        for q, c in enumerate(cfgs):
            if start["reaches"][q]:
                target = target_unit_vector(c.target_latitude_deg, c.target_longitude_deg)
                _down, cross = ranges_m(start["release_position_m"][:, q:q + 1],
                                        start["release_velocity_mps"][:, q:q + 1],
                                        target[:, None])
                near[q] = abs(float(cross[0])) <= TRACK_FILTER_M
        keep = np.flatnonzero(near)
        k_i, j_i = k_i[keep], j_i[keep]
        releases = [releases[q] for q in keep.tolist()]
        cfgs = [cfgs[q] for q in keep.tolist()]
    targets = {(c.target_latitude_deg, c.target_longitude_deg) for c in cfgs}
    for lat, lon in targets:
        sel = [q for q, c in enumerate(cfgs) if (c.target_latitude_deg,
                                                 c.target_longitude_deg) == (lat, lon)]
        got = predict_landings([cfgs[q] for q in sel], [releases[q] for q in sel], lat, lon)
        for key in keys:
            out[key][k_i[sel], j_i[sel]] = got[key]
    return out


@dataclass
class LandingRule(Aim):
    """release_rule landing: the landing of a release at each crossing ahead (within
    AIM_HORIZON_ORBITS, reel held from now), by the coast and the descent
    (core.descent.deliver: one descend_batch over the crossings); while pumping: hold when the
    signed along-track miss of the next crossing reaches zero (more amplitude shortens the
    range) with its miss within target_reach_m; held: arm at the crossing nearest the target."""

    cfg: object
    target_latitude_deg: float
    target_longitude_deg: float
    target_amplitude_rad: float
    period_s: float = 10.0
    reach_m: float = 100e3
    name = "landing"
    last_landings: dict = field(default_factory=dict, kw_only=True)
    cache_key: tuple | None = field(default=None, kw_only=True)
    ref: dict | None = field(default=None, kw_only=True)  # the last full prediction
    held_ref: bool = field(default=False, kw_only=True)
    best_m: float = field(default=math.inf, kw_only=True)
    at_arm_landing: tuple | None = field(default=None, kw_only=True)
    memo: dict = field(default_factory=dict, kw_only=True)
    at_arm_crossing_s: float | None = field(default=None, kw_only=True)
    signs: list = field(default_factory=list, kw_only=True)  # (crossing time, sign, least miss)
    brake: tuple | None = field(default=None, kw_only=True)  # (reel rate, decel): set_reel
    near: bool = field(default=False, kw_only=True)  # the last along-track miss within NEAR_M
    last_along_m: float = field(default=math.inf, kw_only=True)  # the last pumping decision's
    at_release_landing: tuple | None = field(default=None, kw_only=True)

    @classmethod
    def from_config(cls, cfg) -> LandingRule | None:
        if cfg.release_rule != cls.name:
            return None
        return cls(cfg, cfg.target_latitude_deg, cfg.target_longitude_deg,
                   cfg.target_amplitude_rad, cfg.perigee_prediction_period_s, cfg.target_reach_m,
                   reel_accel_max_mps2=cfg.reel_accel_max_mps2)

    @functools.cached_property
    def elastic(self):
        """The tether the prediction librates (core.prediction): the full model's elastic one
        (its stretch on the slow manifold, from the reel's unstretched length), else None (the
        rigid tether of the length given: the reduced model's own; beads: not modelled)."""
        if self.cfg.model != "full":
            return None
        from ..core.models import Tether

        return (Tether(self.cfg.tether_stiffness_n, self.cfg.tether_damping_n_s),
                self.cfg.capsule_mass_kg)

    def crossing_length_m(self, theta, alpha_rate, rest_length_m) -> float:
        """The tether's length at a crossing (alpha 0) of the libration predicted at
        rest_length_m (elastic: the stretched length there, core.models.quasi_static_length_m;
        rigid: the length itself)."""
        elastic = self.elastic
        if elastic is None:
            return rest_length_m
        from ..core.models import quasi_static_length_m

        r, _r_dot, theta_dot, _ = self.cfg.orbit.kinematics(theta)
        return quasi_static_length_m(elastic[0], elastic[1], self.cfg.orbit.mu_m3_s2 / r**3,
                                     theta_dot, 0.0, rest_length_m, alpha_rate)

    def crossings(self, theta, alpha, alpha_rate, length, count=None, brake=None):
        """core.prediction.crossings_ahead within AIM_HORIZON_ORBITS, on this rule's tether."""
        return crossings_ahead(self.cfg.orbit, theta, alpha, alpha_rate, length,
                               AIM_HORIZON_ORBITS * self.cfg.orbit.period_s, count, brake,
                               self.elastic)

    def landings_of(self, releases) -> dict:
        """The predicted landings of these releases (core.descent.Release): predict_landings
        with this rule's config and target."""
        return predict_landings([self.cfg] * len(releases), releases, self.target_latitude_deg,
                                self.target_longitude_deg)

    def refresh(self, time_s, theta, alpha, alpha_rate, length) -> dict:
        """The full prediction: every crossing within AIM_HORIZON_ORBITS (reel held), and the
        next one's sensitivity of the along-track miss to its rate, its time and the tether's
        length (three more releases in the same batch)."""
        from ..core.descent import Release

        cfg = self.cfg
        ahead = self.crossings(theta, alpha, alpha_rate, length, brake=self.brake)
        length = self.rest_length(length)
        releases = [Release.of(cfg, time_s + dt, th, 0.0, rate,
                               self.crossing_length_m(th, rate, length), 0.0)
                    for dt, th, rate in ahead]
        if ahead:
            dt, th, rate = ahead[0]
            length = self.crossing_length_m(th, rate, length)
            releases.append(Release.of(cfg, time_s + dt, th, 0.0, rate * (1.0 + SENS_RATE),
                                       length, 0.0))
            th_later = th + cfg.orbit.kinematics(th)[2] * SENS_TIME_S  # the mother moves on
            releases.append(Release.of(cfg, time_s + dt + SENS_TIME_S, th_later, 0.0, rate,
                                       length, 0.0))
            releases.append(Release.of(cfg, time_s + dt, th, 0.0, rate, length + SENS_LENGTH_M,
                                       0.0))
        got = self.landings_of(releases)
        n = len(ahead)
        ref = {k: v[:n] for k, v in got.items()}
        ref["crossings"] = [(time_s + dt, th, rate) for dt, th, rate in ahead]
        if n:
            a0, a_rate, a_time = got["along_m"][0], got["along_m"][n], got["along_m"][n + 1]
            ref["d_along_d_rate"] = (a_rate - a0) / (ahead[0][2] * SENS_RATE)
            ref["d_along_d_time"] = (a_time - a0) / SENS_TIME_S
            ref["track0_m"] = float(got["track_m"][0])
            ref["d_along_d_length"] = (got["along_m"][n + 2] - a0) / SENS_LENGTH_M
            ref["length_m"] = length
            ref["cross_m"] = math.sqrt(max(float(got["miss_m"][0]) ** 2 - float(a0) ** 2, 0.0)) \
                if math.isfinite(a0) and math.isfinite(got["miss_m"][0]) else math.inf
        return ref

    def next_along(self, time_s, theta, alpha, alpha_rate, length):
        """(along_m, miss_m) of the next crossing by the sensitivity about the last full
        prediction (one crossing propagated: a few ms); None where a full one is needed (no
        reference, another crossing, or the rate moved by more than SENS_VALID)."""
        ref = self.ref
        if ref is None or not ref["crossings"]:
            return None
        got = self.crossings(theta, alpha, alpha_rate, length, 1, self.brake)
        if not got:
            return None
        t_c, th, rate = time_s + got[0][0], got[0][1], got[0][2]
        t_ref, _th_ref, rate_ref = ref["crossings"][0]
        if abs(t_c - t_ref) > SAME_CROSSING_S or abs(rate / rate_ref - 1.0) > SENS_VALID:
            return None
        length_c = self.crossing_length_m(th, rate, self.rest_length(length))
        along = (float(ref["along_m"][0]) + ref["d_along_d_rate"] * (rate - rate_ref)
                 + ref["d_along_d_time"] * (t_c - t_ref)
                 + ref["d_along_d_length"] * (length_c - ref["length_m"]))
        if abs(along) < REFINE_M and abs(t_c - t_ref) > REFINE_S:
            return None  # near the hold: a full prediction about this crossing
        return along, math.hypot(along, ref["cross_m"])

    def decide(self, time_s, theta, alpha, alpha_rate, length, pumping) -> Decision:
        # in continuous time (flight.simulate calls this on every step) the verdict is kept for
        # period_s forward in time, taken afresh on any step back (the event's root search) or
        # a change of phase
        key = self.cache_key
        if (time_s, pumping) in self.memo:  # a time seen: the same verdict (a root search's
            return self.memo[(time_s, pumping)]  # bracket must keep its signs)
        if (key is not None and key[1] == pumping and key[0] <= time_s < key[0] + self.period_s
                and self.raw is not None and not self.near):
            return self.raw
        self.cache_key = (time_s, pumping)
        d = self._decide(time_s, theta, alpha, alpha_rate, length, pumping)
        if len(self.memo) > 256:
            self.memo.clear()
        self.memo[(time_s, pumping)] = d
        return d

    def _decide(self, time_s, theta, alpha, alpha_rate, length, pumping) -> Decision:
        if pumping:
            quick = self.next_along(time_s, theta, alpha, alpha_rate, length)
            if quick is not None:
                return self.pumping_decision(quick[0], quick[1], self.ref["crossings"][0][0], 1,
                                             self.ref["track0_m"])
        elif self.ref is not None and self.ref["crossings"]:
            got = self.crossings(theta, alpha, alpha_rate, length, 1)
            if got and abs(time_s + got[0][0] - self.ref["crossings"][0][0]) <= SAME_CROSSING_S \
                    and self.raw is not None and self.held_ref:
                return self.raw  # held: the same crossings ahead, the same verdict
        self.ref = ref = self.refresh(time_s, theta, alpha, alpha_rate, length)
        self.held_ref = not pumping
        self.last_landings = ref
        miss = [float(m) for m in ref["miss_m"]]
        if not miss:
            return Decision(False, False, math.inf, False, 0, -1.0 if pumping else None)
        nearest = nearest_index(miss, 0.0)
        best = miss[nearest] if nearest is not None else math.inf
        self.best_m = best
        if pumping:
            return self.pumping_decision(float(ref["along_m"][0]), miss[0],
                                         ref["crossings"][0][0], len(miss),
                                         float(ref["track_m"][0]))
        return Decision(False, nearest == 0, best, best <= self.reach_m, len(miss))

    def pumping_decision(self, along, miss, crossing_s, n, track=math.inf) -> Decision:
        """While pumping: the next crossing's along-track miss through zero, either way (the
        landing of a hold moves back and forth by about 1,500 km within a libration: the swing
        law moves the crossing's time), with its miss then within reach, or the miss past its
        least where the along-track miss does not reach zero: landing_margin (the sign at the
        crossing's first prediction and the least miss predicted for it kept in signs)."""
        self.near = math.isfinite(along) and abs(along) < NEAR_M
        self.last_along_m = along if math.isfinite(along) else math.inf
        best = min(miss, self.best_m)
        if not math.isfinite(along):
            return Decision(False, False, best, best <= self.reach_m, n, -1.0)
        entry = next((k for k in range(len(self.signs) - 1, -1, -1)  # the latest that matches
                      if abs(self.signs[k][0] - crossing_s) <= SAME_CROSSING_S), None)
        if entry is None:
            self.signs.append((crossing_s, 1.0 if along >= 0.0 else -1.0, miss))
            entry = len(self.signs) - 1
        t_c, sign, least = self.signs[entry]
        least = min(least, miss)
        self.signs[entry] = (t_c, sign, least)
        margin = landing_margin(along, miss, sign, least, self.reach_m, track)
        hold = margin >= 0.0
        return Decision(hold, hold, miss if hold else best, best <= self.reach_m, n, margin)

    def length_for(self, length_m, reel_length_m, reel_rate_mps, accel_max_mps2) -> float:
        """The landing rule predicts from the tether's length (the elastic tether: the reel's,
        its unstretched one) and the reel braking from its present rate to rest (every
        integrator: flight.simulate's machine, MissionMachine.aim_length_of, and the sampled
        loops through sample())."""
        self.set_reel(reel_rate_mps, accel_max_mps2)
        return length_m if self.elastic is None else reel_length_m

    def revisit_s(self, d: Decision) -> float:
        """While pumping, within |along| / ALONG_RATE_MAX_MPS (at most period_s): the hold is
        taken within a sample of where the along-track miss passes zero."""
        if d.margin is None or not math.isfinite(self.last_along_m):
            return self.period_s
        return min(self.period_s, abs(self.last_along_m) / ALONG_RATE_MAX_MPS)

    def set_reel(self, reel_rate_mps: float, accel_max_mps2: float) -> None:
        """The reel's rate now and its braking limit: a hold from now brakes it to rest
        (core.prediction.braked) before the libration is propagated at the rest length."""
        self.brake = (reel_rate_mps, accel_max_mps2) if reel_rate_mps != 0.0 else None

    def rest_length(self, length_m: float) -> float:
        if self.brake is None:
            return length_m
        return rest_length_m(length_m, *self.brake)

    def note_arm(self, time_s, theta, alpha, alpha_rate, length) -> None:
        """The landing predicted when the rule arms: a full prediction from that state (the
        summary's predicted_landing_deg, against the flown one)."""
        ref = self.refresh(time_s, theta, alpha, alpha_rate, length)
        if ref["crossings"]:
            self.at_arm_landing = (float(ref["lat"][0]), float(ref["lon"][0]))
            miss = float(ref["miss_m"][0])
            self.at_arm = Decision(True, True, miss, miss <= self.reach_m, len(ref["crossings"]))
            self.at_arm_crossing_s = ref["crossings"][0][0]

    def note_release(self, record: dict) -> None:
        """The landing predicted from the release's own state (the rule's coast and descent:
        within 1 km of the flown one, test_landing), the summary's predicted_at_release_km."""
        from ..core.descent import release_of_record

        if not record:
            return
        got = self.landings_of([release_of_record(self.cfg, record)])
        miss = float(got["miss_m"][0])
        self.at_release = Decision(False, True, miss, miss <= self.reach_m, 1)
        self.at_release_landing = (float(got["lat"][0]), float(got["lon"][0]))

    def report(self) -> dict:
        out = super().report()
        out.update(target_latitude_deg=self.target_latitude_deg,
                   target_longitude_deg=self.target_longitude_deg,
                   reach_km=self.reach_m / 1e3)
        if self.at_arm_landing is not None:
            out["predicted_landing_deg"] = list(self.at_arm_landing)
            out["predicted_release_time_s"] = self.at_arm_crossing_s
        if self.at_release_landing is not None:
            out["predicted_landing_at_release_deg"] = list(self.at_release_landing)
        return out


AIMING_RULES = (PerigeeRule, LandingRule)


def aims(release_rule: str) -> bool:
    """release_rule names an aiming rule (it arms, not the hold), without building it."""
    return any(release_rule == rule.name for rule in AIMING_RULES)


def outcome_rule(cfg) -> Aim | None:
    """The aiming rule a config's release_rule chooses (None: the amplitude rule)."""
    return next((r for r in (rule.from_config(cfg) for rule in AIMING_RULES) if r), None)


def flown_miss_km(cfg, landing: dict) -> float | None:
    """The flown landing's distance from cfg's target [km] (None if it did not land)."""
    lat, lon = landing.get("landing_latitude_deg"), landing.get("landing_longitude_deg")
    if lat is None or not math.isfinite(lat):
        return None
    return float(great_circle_m(lat, lon, cfg.target_latitude_deg,
                                cfg.target_longitude_deg)) / 1e3


def with_landing(cfg, summary: dict) -> dict:
    """A mission summary's release with its entry to the ground (core.descent.landing_summary)
    and, with release_rule landing, its guidance with the flown miss (flown_miss_km): what
    simulate, mission and hil print."""
    if summary.get("release"):
        from ..core.descent import landing_summary

        summary["release"]["landing"] = landing_summary(cfg, summary["release"])
        if cfg.release_rule == "landing" and summary.get("guidance"):
            summary["guidance"]["flown_miss_km"] = flown_miss_km(
                cfg, summary["release"]["landing"])
    return summary


def guidance_line(guide: dict) -> str:
    """The summary's guidance in one line (km at the human edge): reach and the predicted miss
    (or perigee) before the mission, at the arming and at the release, and the flown miss."""
    def km(v):
        return "-" if v is None else f"{v:.1f} km"
    what = "miss" if guide["rule"] == "landing" else "perigee altitude"
    return (f"  guidance ({guide['rule']}): predicted {what} before "
            f"{km(guide['predicted_before_km'])}, at arming {km(guide['predicted_at_arm_km'])}, "
            f"at release {km(guide.get('predicted_at_release_km'))}, in reach: "
            f"{guide['in_reach']}"
            + (f", flown miss {km(guide['flown_miss_km'])}" if "flown_miss_km" in guide else ""))


class ArmByPerigee(Rule):
    """release_rule perigee or landing (the aiming rule, m.aim: Aim): the rule's decision at a
    state (a prediction per evaluation: only until armed, not during a deployment): while
    pumping it fires where the rule holds (and may arm; the landing rule's margin is
    continuous, located by the integrator), once held where the next crossing is the chosen
    one. Its transition holds the reel if it is pumping, and arms if the decision says so."""

    name = "arm"

    def condition(self, t, y, m):
        if m.armed or m.deploying:
            return -1.0
        d = m.aim.evaluate(t, y[0], y[1], y[2], m.aim_length_of(t, y), m.pump)
        if m.pump and d.margin is not None:
            return d.margin
        return 1.0 if d.arm or (m.pump and d.hold) else -1.0

    def transition(self, m, t, y) -> None:
        m.arm_by_perigee(t, y)


ARM_PERIGEE = ArmByPerigee()
