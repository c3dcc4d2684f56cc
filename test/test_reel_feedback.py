"""mission.reel_feedback: which /joint_states samples the plant takes, and its reel estimate."""

import math

from tether_deployer.core.reel import ReelLimits
from tether_deployer.mission.reel_feedback import (
    ACCEPTED,
    ANCHORED,
    DUPLICATE,
    REFUSED,
    ReelFeedback,
    ReelSample,
)

LIMITS = ReelLimits(3.0, 0.05, 100.0, 60000.0)
S = 1_000_000_000


def _feedback(**kw):
    return ReelFeedback(LIMITS, kw.pop("tol", 0.01), kw.pop("lead", 2.0), **kw)


def _ramp(k, dt=2.0, accel=0.05, l0=25000.0):
    """A reel accelerating from rest at accel: sample k, dt apart."""
    t = k * dt
    return ReelSample(round(t * S), l0 + 0.5 * accel * t * t, accel * t)


def test_a_stream_the_reel_can_make_is_accepted():
    f = _feedback()
    kinds = [f.offer(_ramp(k), _ramp(k).stamp_ns)[0] for k in range(20)]
    assert kinds == [ANCHORED] + [ACCEPTED] * 19
    assert f.accepted == 20 and sum(f.refused.values()) == 0


def test_duplicates_are_ignored_and_older_or_reused_stamps_refused():
    f = _feedback()
    f.offer(_ramp(0), 0)
    f.offer(_ramp(1), 2 * S)
    assert f.offer(_ramp(1), 2 * S)[0] == DUPLICATE
    assert f.offer(_ramp(0), 2 * S)[0] == REFUSED
    stamp, length, rate = _ramp(1)
    kind, reason = f.offer(ReelSample(stamp, length + 1.0, rate), 2 * S)
    assert kind == REFUSED and "again" in reason
    assert f.refused["stamp"] == 2 and f.duplicates == 1


def test_not_finite_out_of_range_and_future_samples_are_refused():
    f = _feedback()
    f.offer(_ramp(0), 0)
    assert f.offer(ReelSample(S, math.nan, 0.0), S)[0] == REFUSED
    assert f.offer(ReelSample(S, 25000.0, math.inf), S)[0] == REFUSED
    assert f.offer(ReelSample(S, 25000.0, 3.5), S)[1].startswith("rate")
    assert f.offer(ReelSample(S, 99.0, 0.0), S)[1].startswith("length")
    assert "ahead" in f.offer(ReelSample(10 * S, 25000.0, 0.0), 0)[1]
    assert f.refused == {"not_finite": 2, "stamp": 1, "range": 2, "implausible": 0}


def test_a_jump_is_refused_once_and_followed_when_the_stream_continues_it():
    f = _feedback()
    for k in range(5):
        f.offer(_ramp(k), _ramp(k).stamp_ns)
    jumped = [ReelSample(s.stamp_ns, s.length_m + 50.0, s.rate_mps)
              for s in (_ramp(5), _ramp(6), _ramp(7))]
    assert f.offer(jumped[0], jumped[0].stamp_ns)[0] == REFUSED
    assert f.newest == _ramp(4)  # one sample moves nothing
    assert f.offer(jumped[1], jumped[1].stamp_ns)[0] == ANCHORED
    assert f.offer(jumped[2], jumped[2].stamp_ns)[0] == ACCEPTED
    assert f.reanchors == 1 and f.refused["implausible"] == 1


def test_a_rate_step_beyond_the_acceleration_is_refused():
    f = _feedback()
    f.offer(ReelSample(0, 25000.0, 0.0), 0)
    kind, reason = f.offer(ReelSample(S, 25000.5, 1.0), S)
    assert kind == REFUSED and "rate jumps" in reason


def test_quantization_within_the_tolerance_is_accepted():
    f = _feedback(tol=0.002)
    q = 2 * math.pi * 0.1 / 4096  # 4096 counts/rev on a 0.1 m spool: 0.15 mm
    for k in range(50):
        s = _ramp(k, dt=0.1)
        quantized = ReelSample(s.stamp_ns, math.floor(s.length_m / q) * q, s.rate_mps)
        assert f.offer(quantized, s.stamp_ns)[0] in (ACCEPTED, ANCHORED)


def test_estimate_interpolates_extrapolates_within_the_bound_and_holds():
    f = _feedback()
    f.offer(ReelSample(0, 1000.0, 1.0), 0)
    f.offer(ReelSample(2 * S, 1002.0, 1.0), 2 * S)
    assert f.estimate(S, 0.0) == (1001.0, 1.0)
    assert f.estimate(3 * S, 2.0) == (1003.0, 1.0)
    assert f.estimate(10 * S, 2.0) == (1004.0, 1.0)  # extrapolated 2 s, then held
    assert f.estimate(3 * S, 0.0) == (1002.0, 1.0)  # zero-order hold
    assert f.at(2 * S + 10) == ReelSample(2 * S, 1002.0, 1.0)
    assert f.at(S) is None
    assert _feedback().estimate(0, 1.0) is None
