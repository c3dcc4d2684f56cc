"""Fault rows of the estimator in the loop (docs/reliability.md): bad sensor readings, bursts of
forged readings on every channel, and an angle sensor that jumps so far the filter diverges.

The mission is the campaign's short one (faultlab.rows.SHORT) flown on config/sensors.yaml's
sensor suite through the estimator node (state_source estimate). A probe node publishes bad
readings onto the plant's sensor topics next to the real ones; the divergence row moves the
plant's own exit-angle sensor (its bias, in nodes.sensors' model) by 0.3 rad for good.

forged_reading and burst build the forged readings (here as messages, in test_estimation.py fed
to the filter directly): one pattern of attack, one place.
"""

from __future__ import annotations

import math

from sensor_msgs.msg import JointState

from tether_deployer.nodes.sensors import EXIT_ANGLE_TOPIC, TOPICS, TYPES, to_message
from tether_deployer.nodes.topics import ESTIMATE_TOPIC
from tether_deployer.reports.sensing import sensor_suite

from .forgery import BURST, BURST_CHANNELS, BURST_KINDS, DRIFT, burst
from .rows import Row, attacked_mission, short_config

BAD_AT_STEP = 300
JUMP_AT_STEP = 500
JUMP_RAD = 0.3


def _estimated_config(**changes):
    cfg = short_config()
    return cfg.replace(state_source="estimate", **{**sensor_suite(cfg), **changes})


def _angle_msg(stamp_s: float, value: float) -> JointState:
    msg = JointState()
    msg.header.frame_id = "orbital"
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_s * 1e9 + 0.5), 10**9)
    msg.name = ["tether_exit"]
    msg.position = [value]
    return msg


def _released_at_the_vertical(row, got: dict, cfg) -> None:
    sep, rel = got["separation"], got["release"]
    row.check("released once", got["status"] == "released"
              and got["messages_by_topic"]["separation"] == 1 and sep is not None)
    if sep is None:
        return
    row.check("alpha_rate > 0, |alpha| within one step of alpha_rate",
              sep["alpha_rate_rad_s"] > 0.0
              and abs(rel["alpha_rad"]) <= sep["alpha_rate_rad_s"] / cfg.control_rate_hz)


def bad_sensor_readings():
    kinds = {"not_finite": "NaN", "stale": "stamped 60 s ago", "out_of_order": "stamped 3 s ago "
             "(before the fused horizon)", "gate": "0.5 rad off the truth",
             "saturated": "at the sensor's +1.396 rad limit"}
    row = Row("bad sensor readings (estimator in the loop)", "lockstep",
              "at step 300, one exit-angle reading each: " + ", ".join(kinds.values()),
              "each refused and counted by its kind, never fused; no divergence; released "
              "once at the vertical")
    cfg = _estimated_config()

    def setup(probe):
        probe.notes["pub"] = probe.node.create_publisher(JointState, EXIT_ANGLE_TOPIC, 10)

    def on_state(probe, m):
        if m.step != BAD_AT_STEP:
            return
        now = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
        pub = probe.notes["pub"]
        for stamp, value in ((now, math.nan), (now - 60.0, 0.0), (now - 3.0, m.alpha_rad),
                             (now, m.alpha_rad + 0.5), (now, 1.396)):
            pub.publish(_angle_msg(stamp, value))

    got, _probe = attacked_mission(row, cfg, on_state, setup)
    est = got.get("estimator") or {}
    rejected = est.get("rejected", {})
    for kind in kinds:
        row.check(f"refused as {kind}", rejected.get(kind, 0) >= 1)
    row.check("not diverged", est.get("diverged") is False)
    _released_at_the_vertical(row, got, cfg)
    sep = got["separation"]
    row.outcome = (f"estimator refused {', '.join(f'{k} {rejected.get(k, 0)}' for k in kinds)}"
                   f", slack {rejected.get('slack', 0)}; diverged {est.get('diverged')}; "
                   + (f"released once at t = {sep['stamp_s']:.0f} s, alpha "
                      f"{got['release']['alpha_rad']:.2e} rad, alpha_rate "
                      f"{sep['alpha_rate_rad_s']:.2e} rad/s" if sep else "no release"))
    return row


def estimator_divergence():
    n = short_config().estimator_divergence_samples
    row = Row("angle sensor jumps: the estimator diverges, then re-initialises", "lockstep",
              f"at step {JUMP_AT_STEP} the exit-angle sensor's bias jumps by {JUMP_RAD} rad "
              "and stays (relative GNSS off: nothing else sees the angle)",
              f"no angle reading accepted for {n} of its periods: the estimator says it "
              "diverged (/diagnostics ERROR, NaN estimates), the controller holds the reel, "
              f"the release logic disarms; after {n} consecutive readings that agree with "
              "each other it re-initialises (on the jumped sensor: without the GNSS its bias "
              "is not observable) and is trusted again once converged; no release away from "
              "the plant's own vertical")
    cfg = _estimated_config(sensor_gnss_dropout=1.0, time_limit_orbits=1.0)

    def on_state(probe, m):
        if m.step == JUMP_AT_STEP:
            probe.plant.sensors.suite.channels["exit_angle"].bias += JUMP_RAD
        nan = [s for s in probe.notes["nan"] if s > JUMP_AT_STEP]
        if nan and m.step == nan[0] + 5:  # inside the first NaN stretch
            probe.notes["armed_after"] = probe.release.trigger.armed

    got, probe = attacked_mission(row, cfg, on_state, lambda probe: _burst_probe(probe, ()))
    f = got["faults"]
    nan = [s for s in probe.notes["nan"] if s > JUMP_AT_STEP]
    valid = [s for s in probe.notes["valid"] if nan and s > nan[0]]
    stretches = sum(1 for a, b in zip([None] + nan, nan, strict=False) if a is None or b > a + 1)
    row.check("diverged: NaN estimates after the jump", len(nan) >= n)
    row.check("release logic disarmed in the NaN stretch", probe.notes.get("armed_after")
              is False)
    row.check("controller held on every NaN estimate",
              f["controller_rejected"]["invalid"] >= len(nan))
    row.check("re-initialised: trusted estimates again after the first NaN", len(valid) > 0)
    rel = got["release"]
    row.check("no release away from the vertical", rel is None or abs(rel["alpha_rad"])
              <= probe.plant.interlock.alpha_tolerance_rad)
    row.outcome = (f"{len(nan)} NaN estimates from step {nan[0] if nan else '-'} in "
                   f"{stretches} stretches, {len(valid)} trusted ones between them (each "
                   "start on the jumped sensor drifts off the real dynamics and diverges "
                   f"again); release armed in the first stretch {probe.notes.get('armed_after')}"
                   f"; controller refused invalid {f['controller_rejected']['invalid']}; "
                   f"separations requested {got['messages_by_topic']['separation']}, refused by "
                   f"the plant {f['rejected_separations']}; status {got['status']}")
    return row


def _burst_probe(probe, topics) -> None:
    """Publishers on the sensor topics; the latest genuine reading of each channel (what the
    plant's own sensors delivered, as its SensorPublisher samples them); and the estimates: how
    many were NaN while the capsule was attached after the first burst (notes["nan_after"])."""
    from tether_deployer.nodes.topics import LOCKSTEP, STATE_QOS
    from tether_deployer_msgs.msg import TetherState

    node, qos = probe.node, STATE_QOS[LOCKSTEP]
    sensors = probe.plant.sensors
    latest = {}
    probe.notes.update(pub={t: node.create_publisher(TYPES[t], t, qos) for t in topics},
                       latest=latest, nan_after=0, sent={}, first=None, specs=sensors.specs,
                       nan=[], valid=[])
    sample = sensors.suite.sample

    def sampled(t, truth):
        readings = sample(t, truth)
        latest.update((m.channel, m) for m in readings)
        return readings

    sensors.suite.sample = sampled

    def on_estimate(msg):
        if msg.capsule_attached:
            probe.notes["valid" if math.isfinite(msg.alpha_rad) else "nan"].append(msg.step)
        first = probe.notes["first"]
        if first is not None and msg.step > first and msg.capsule_attached and \
                not math.isfinite(msg.alpha_rad):
            probe.notes["nan_after"] += 1

    node.create_subscription(TetherState, ESTIMATE_TOPIC, on_estimate, qos)


def _send_burst(probe, kind: str, channel: str, now: float, control_rate_hz: float) -> None:
    m = probe.notes["latest"].get(channel)
    if m is None:
        return
    spec = probe.notes["specs"][channel]
    period = max(1.0 / control_rate_hz, 1.0 / (spec.rate_hz or control_rate_hz))
    before, after = burst(kind, m, now, period)
    pub = probe.notes["pub"][TOPICS[channel]]
    for r in before + after:
        pub.publish(to_message(r))
    probe.notes["sent"][(channel, kind)] = len(before) + len(after)
    if probe.notes["first"] is None:
        probe.notes["first"] = probe.notes["step"]


def _nominal_step(cfg) -> int | None:
    """The same mission's release step without the attack (the sampled loop: the nodes match
    it within a step, test_estimator_nodes.py)."""
    from tether_deployer.flight.plant import run_sampled_mission

    release = run_sampled_mission(cfg).release
    return release["step"] if release else None


def _burst_checks(row, got: dict, probe, cfg, nominal: int | None) -> dict:
    est = got.get("estimator") or {}
    rejected = est.get("rejected", {})
    row.check("not diverged", est.get("diverged") is False)
    row.check("no NaN estimate after the first burst", probe.notes["nan_after"] == 0)
    _released_at_the_vertical(row, got, cfg)
    rel = got["release"]
    row.check("released within a step of the mission without the bursts",
              rel is not None and nominal is not None and abs(rel["step"] - nominal) <= 1)
    return rejected


def exit_angle_burst():
    """Issue 23: 25 forged exit-angle readings 0.5 rad off, all with one stamp."""
    row = Row("25 forged exit-angle readings at one stamp (estimator in the loop)", "lockstep",
              f"at step {BAD_AT_STEP}, {BURST} exit-angle readings 0.5 rad off the plant's "
              "latest reading, all stamped at the state's time",
              "each refused by the gate and counted, and nothing else (not evidence of a "
              "divergence): no NaN estimate; released once at the vertical, within a step of "
              "the mission without them")
    cfg = _estimated_config()
    nominal = _nominal_step(cfg)

    def on_state(probe, m):
        probe.notes["step"] = m.step
        if m.step == BAD_AT_STEP:
            now = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            _send_burst(probe, "same_stamp", "exit_angle", now, cfg.control_rate_hz)

    got, probe = attacked_mission(row, cfg, on_state,
                                  lambda probe: _burst_probe(probe, (EXIT_ANGLE_TOPIC,)))
    rejected = _burst_checks(row, got, probe, cfg, nominal)
    row.check(f"{BURST} refused by the gate", rejected.get("gate", 0) >= BURST)
    rel = got["release"]
    row.outcome = (f"sent {sum(probe.notes['sent'].values())}; estimator refused gate "
                   f"{rejected.get('gate', 0)}; diverged {got.get('estimator', {}).get('diverged')}"
                   f"; NaN estimates after {probe.notes['nan_after']}; "
                   + (f"released once at step {rel['step']} (without the burst {nominal}), "
                      f"alpha {rel['alpha_rad']:.2e} rad" if rel else "no release"))
    return row


def sensor_bursts():
    """Every kind of burst (burst()) on every channel, one a step from step 300."""
    pairs = [(ch, kind) for ch in BURST_CHANNELS for kind in BURST_KINDS]
    row = Row("bursts of forged readings on every sensor channel (estimator in the loop)",
              "lockstep",
              f"from step {BAD_AT_STEP}, one burst a step on the exit angle, GNSS, load cell, "
              f"reel length and rate: {BURST} at one stamp far off; the latest reading and a "
              f"far-off one alternating {BURST} times; a slow drift of {DRIFT} at fresh "
              "stamps (half a sigma a reading)",
              "refused readings counted by kind, never evidence: no divergence, no NaN "
              "estimate; released once at the vertical, within a step of the mission "
              "without them")
    cfg = _estimated_config()
    nominal = _nominal_step(cfg)

    def on_state(probe, m):
        probe.notes["step"] = m.step
        j = m.step - BAD_AT_STEP
        if 0 <= j < len(pairs):
            now = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            _send_burst(probe, pairs[j][1], pairs[j][0], now, cfg.control_rate_hz)

    got, probe = attacked_mission(row, cfg, on_state,
                                  lambda probe: _burst_probe(probe, tuple(TOPICS.values())))
    sent = probe.notes["sent"]
    row.check("every burst sent", len(sent) == len(pairs))
    rejected = _burst_checks(row, got, probe, cfg, nominal)
    row.check("same-stamp bursts of the angle and GNSS refused by the gate",
              rejected.get("gate", 0) >= 2 * BURST)
    row.check("the alternating bursts' repeats refused as repeats",
              rejected.get("repeat", 0) >= len(BURST_CHANNELS) * BURST)
    rel = got["release"]
    est = got.get("estimator") or {}
    row.outcome = (f"sent {sum(sent.values())} in {len(sent)} bursts; estimator refused "
                   + ", ".join(f"{k} {v}" for k, v in rejected.items() if v)
                   + f"; diverged {est.get('diverged')}; NaN estimates after "
                   f"{probe.notes['nan_after']}; "
                   + (f"released once at step {rel['step']} (without the bursts {nominal}), "
                      f"alpha {rel['alpha_rad']:.2e} rad" if rel else "no release"))
    return row


SENSING = (bad_sensor_readings, exit_angle_burst, sensor_bursts, estimator_divergence)
