"""mission.reel_feedback: which /joint_states samples the plant takes, and its reel estimate."""

import math

import pytest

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
    assert f.refused == {"not_finite": 2, "source": 0, "publishers": 0, "stamp": 1, "range": 2,
                         "implausible": 0}


def test_a_jump_is_refused_and_so_is_every_sample_that_continues_it():
    """The attack of issue 23: forged samples 20 km below the reel that continue each other
    used to re-anchor the stream on the second; now none moves the reel, the 3rd, the 10th,
    the 20th, and the reel's own stream goes on from its last accepted sample."""
    f = _feedback()
    for k in range(5):
        f.offer(_ramp(k), _ramp(k).stamp_ns)
    forged = [ReelSample(s.stamp_ns, s.length_m - 20000.0, s.rate_mps)
              for s in (_ramp(k) for k in range(5, 25))]
    for k, s in enumerate(forged):
        kind, reason = f.offer(s, s.stamp_ns)
        assert kind == REFUSED, k
        assert f.newest == _ramp(4)
    assert f.refused["implausible"] == 20 and f.reanchors == 0
    assert f.estimate(_ramp(25).stamp_ns, 2.0)[0] == pytest.approx(_ramp(4).length_m + 0.4 * 2.0)
    assert f.offer(_ramp(25), _ramp(25).stamp_ns)[0] == ACCEPTED  # 42 s on: within its reach
    assert f.offer(_ramp(26), _ramp(26).stamp_ns)[0] == ACCEPTED


def test_a_gap_is_bounded_by_the_reels_reach_at_its_rate_limit():
    """100 s from 3 m/s (the limit 3 m/s, 5 % margin: 3.15) reaches at most 314.89 m: 300 m is
    taken, 400 m refused although the two rates' trapezoid with the acceleration's dt^2 allows
    500 m."""
    for moved, kind in ((300.0, ACCEPTED), (314.8, ACCEPTED), (400.0, REFUSED)):
        f = _feedback()
        f.offer(ReelSample(0, 25000.0, 3.0), 0)
        got, reason = f.offer(ReelSample(100 * S, 25000.0 + moved, 3.0), 100 * S)
        assert got == kind, (moved, reason)
    assert "reach" in reason
    f = _feedback()  # reeling in from rest, 100 s: at most 3.15 * 100 - 3.15^2 / (2 * 0.1)
    f.offer(ReelSample(0, 25000.0, 0.0), 0)
    assert f.reach_m(-0.0, 100.0) == pytest.approx(315.0 - 3.15**2 / 0.2)
    assert f.offer(ReelSample(100 * S, 25000.0 - 280.0, 0.0), 100 * S)[0] == REFUSED


def test_after_a_loss_the_stream_reanchors_within_what_the_reel_could_reach_in_the_gap():
    f = _feedback()
    f.offer(ReelSample(0, 25000.0, 3.0), 0)
    f.lose()
    kind, reason = f.offer(ReelSample(100 * S, 25400.0, 3.0), 100 * S)
    assert kind == REFUSED and "reach" in reason and f.lost  # beyond the gap's reach: still lost
    assert f.offer(ReelSample(101 * S, 25000.0 - 20000.0, 0.0), 101 * S)[0] == REFUSED
    assert f.offer(ReelSample(102 * S, 25300.0, 2.0), 102 * S)[0] == ANCHORED
    assert f.reanchors == 1 and not f.lost
    assert f.offer(ReelSample(104 * S, 25304.0, 2.0), 104 * S)[0] == ACCEPTED


def test_a_second_publishers_samples_are_refused_by_their_sequence_numbers():
    """The driver's samples carry its publication sequence numbers 500, 501, ...; an intruder
    numbers its own from 1: its samples are refused as another source even when they continue
    the reel's motion exactly, and the driver's go on. Without sequence numbers two counted
    publishers refuse every sample. After a loss a restarted driver (from 1 again) binds."""
    f = _feedback()
    assert f.offer(_ramp(0), 0, sequence=500)[0] == ANCHORED
    assert f.offer(_ramp(1), _ramp(1).stamp_ns, sequence=1, publishers=2)[0] == REFUSED
    assert f.refused["source"] == 1 and f.newest == _ramp(0)
    assert f.offer(_ramp(1), _ramp(1).stamp_ns, sequence=501, publishers=2)[0] == ACCEPTED
    kind, reason = f.offer(_ramp(2), _ramp(2).stamp_ns, sequence=501, publishers=2)
    assert kind == REFUSED and "another publisher" in reason
    kind, reason = f.offer(_ramp(2), _ramp(2).stamp_ns, publishers=2)
    assert kind == REFUSED and f.refused["publishers"] == 1
    assert f.offer(_ramp(2), _ramp(2).stamp_ns, publishers=1)[0] == ACCEPTED
    assert f.offer(_ramp(3), _ramp(3).stamp_ns, sequence=2)[0] == REFUSED
    f.lose()
    assert f.offer(_ramp(3), _ramp(3).stamp_ns, sequence=1)[0] == ANCHORED
    assert f.sequence == 1 and f.offer(_ramp(4), _ramp(4).stamp_ns, sequence=2)[0] == ACCEPTED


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
