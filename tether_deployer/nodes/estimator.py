"""Estimator node: the libration state from what the spacecraft measures.

Reads the plant's sensor topics (nodes.sensors) and, for the clock and the mother's own orbit
only, the plant's tether/state (step, stamp, true anomaly and its rate, orbit radius, the reel's
own length and rate, whether the capsule is attached: what the mother knows of itself). Its
alpha, alpha_rate, length and amplitude are not read. For each state it publishes

  tether/state_estimate             TetherState: the same step and stamp, alpha, alpha_rate and
                                    amplitude_estimate_rad from core.estimation's EKF
                                    (state_source estimate) or the raw readings (measured); NaN
                                    while the filter has not converged or has diverged (the
                                    controller then holds, the release logic disarms)
  tether/state_estimate/covariance  std_msgs/Float64MultiArray: the 3 x 3 covariance of
                                    (alpha, alpha_rate, angle bias) row-major, then the
                                    amplitude's standard deviation [rad]
  /diagnostics                      accepted readings, refused by kind, NIS mean, diverged
                                    (divergences, re-initialisations, broken runs)

What it publishes for a state is onboard.estimator.EstimatorCore's. The filter is
core.observer.Observer's (one copy for the sampled loop and this node), and so is
its recovery rule (core.estimation: a diverged filter re-initialises from a run of agreeing
readings; NaN is published until that new start has converged). Lifecycle like the
controller: active after configure + activate (autostart); configure starts a fresh filter.
"""

from __future__ import annotations

import array
import time

from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from tether_deployer_msgs.msg import TetherState

from ..onboard.actions import REPORT
from ..onboard.estimator import Estimate, EstimatorCore
from .diagnostics import ERROR, OK, WARN, Diagnostics, Throttle, diagnostic_status
from .lifecycle import GuardedLifecycleNode
from .onboard_io import log, state_in
from .params import declare_parameters, mission_keys
from .plant_topics import AUX_MATCH_REFRESH_S
from .runtime import autostart, run_node
from .sensors import TOPICS, TYPES, measurement_from
from .topics import COVARIANCE_TOPIC, ESTIMATE_TOPIC, STATE_QOS, STATE_TOPIC, subscribe_state

# what the estimator takes of a MissionConfig (parameters.yaml): the sensors, the filter's
# keys and its evidence gate's (mission.evidence)
ESTIMATOR_KEYS = mission_keys("estimator")


class EstimatorNode(GuardedLifecycleNode):
    NODE_NAME = "estimator"

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_parameters(self, self.NODE_NAME)  # parameters.yaml
        self.core = EstimatorCore(self.params.mission_config())
        self.cfg = self.core.cfg
        self.active = False
        self.published = {"state_estimate": 0, "covariance": 0}
        self.not_ours = 0
        self._pending: list = []
        self._throttle = Throttle(self.get_logger())
        qos = STATE_QOS[self.params["time_mode"]]
        self._pub = self.create_publisher(TetherState, ESTIMATE_TOPIC, qos)
        self._cov_pub = self.create_publisher(Float64MultiArray, COVARIANCE_TOPIC, qos)
        self._out = TetherState()
        self._cov = Float64MultiArray()
        self._cov_match_wall = 0.0  # next time the covariance's subscribers are counted
        self._cov_matched = False
        self._cov.layout.dim = [MultiArrayDimension(label="covariance_then_amplitude_sigma",
                                                    size=10, stride=10)]
        for topic in dict.fromkeys(TOPICS.values()):
            self.create_subscription(TYPES[topic], topic,
                                     lambda msg, topic=topic: self._pending.append((topic, msg)),
                                     qos)
        subscribe_state(self, STATE_TOPIC, self._on_state, qos)
        self.diagnostics_pub = Diagnostics(self, self.params["diagnostics_period_s"])
        autostart(self)

    # -- lifecycle -----------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A fresh filter (the operator's way to start over; a divergence recovers by itself)."""
        self.core.reset()
        self._pending = []
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = True
        self.get_logger().info(f"estimator active ({self.cfg.state_source})")
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        return TransitionCallbackReturn.SUCCESS

    # -- diagnostics ---------------------------------------------------------------------------
    def diagnostics(self) -> list:
        ekf = self.observer.ekf
        nis = ekf.nis[-1000:]
        if not self.active:
            level, text = WARN, "inactive"
        elif self.observer.diverged:
            run = ", ".join(f"{c} {n}/{ekf.s.divergence_samples}" for c, n in ekf.run.items())
            level, text = ERROR, (f"diverged: {ekf.diverged_reason}; re-initialising "
                                  f"(agreeing readings: {run or 'none yet'})")
        elif not self.observer.ready:
            level, text = WARN, "converging: no estimate published yet"
        else:
            level, text = OK, "tracking"
        values = {"accepted": ekf.accepted, "readings": self.core.readings,
                  "not_sensor_messages": self.not_ours,
                  "nis_mean_last_1000": sum(nis) / len(nis) if nis else "",
                  "diverged": self.observer.diverged, "divergences": ekf.divergences,
                  "reinitialisations": ekf.epoch, "broken_runs": ekf.restarts,
                  "diverged_reason": ekf.diverged_reason, "last_reason": ekf.last_reason}
        values.update({f"rejected_{k}": v for k, v in ekf.rejected.items()})
        return [diagnostic_status(f"{self.get_name()}: estimate", level, text, values)]

    # -- input ---------------------------------------------------------------------------------
    @property
    def observer(self):
        return self.core.observer

    @property
    def readings(self) -> int:
        return self.core.readings

    def _on_state(self, msg: TetherState) -> None:
        if not self.active:
            return
        if self.core.is_resend(msg.step):
            self._pub.publish(self._out)  # the same answer again (counted: it is on the topic)
            self.published["state_estimate"] += 1
            return
        state = state_in(msg)
        now = state.stamp_ns * 1e-9
        readings = []
        for topic, m in self._pending:
            reading = measurement_from(topic, m, now, self.core.ekf_specs)
            if reading is None:
                self.not_ours += 1
            else:
                readings.append(reading)
        self._pending = []
        for a in self.core.on_state(state, readings):
            if type(a) is Estimate:
                self._publish(msg, a)
            elif a == REPORT:
                self.diagnostics_pub.publish()
            else:
                log(self, self._throttle, a)

    def _publish(self, msg: TetherState, e: Estimate) -> None:
        out = self._out  # the state's own fields, each written out (every step)
        stamp, header = out.header.stamp, msg.header  # a message read from its bytes
        stamp.sec, stamp.nanosec = header.stamp.sec, header.stamp.nanosec
        out.header.frame_id = header.frame_id
        out.step = msg.step
        out.length_rate_mps = msg.length_rate_mps
        out.reel_length_m = msg.reel_length_m
        out.reel_rate_mps = msg.reel_rate_mps
        out.tension_n = msg.tension_n
        out.true_anomaly_rad = msg.true_anomaly_rad
        out.true_anomaly_rate_rad_s = msg.true_anomaly_rate_rad_s
        out.orbit_radius_m = msg.orbit_radius_m
        out.capsule_attached = msg.capsule_attached
        # the exit sensor's out-of-plane channel, passed on
        out.out_of_plane_rad = msg.out_of_plane_rad
        out.out_of_plane_rate_rad_s = msg.out_of_plane_rate_rad_s
        out.length_m = msg.reel_length_m  # the filter's reduced model: l = l0
        out.alpha_rad, out.alpha_rate_rad_s = e.alpha_rad, e.alpha_rate_rad_s
        out.amplitude_estimate_rad = e.amplitude_estimate_rad
        self._pub.publish(out)
        self.published["state_estimate"] += 1
        if e.covariance is not None and self._covariance_matched():
            self._cov.data = array.array("d", e.covariance)  # taken as it is (no checks)
            self._cov_pub.publish(self._cov)
            self.published["covariance"] += 1

    def _covariance_matched(self) -> bool:
        """The covariance goes out only while it has a subscriber (nothing in the control loop
        reads it; building and serializing it for nobody cost about as much as a sensor
        reading, every step), as the plant's viewer topics (nodes.plant_topics): the count is
        asked again every AUX_MATCH_REFRESH_S of wall time; `published` counts what was sent."""
        now = time.monotonic()
        if now >= self._cov_match_wall:
            self._cov_match_wall = now + AUX_MATCH_REFRESH_S
            self._cov_matched = self._cov_pub.get_subscription_count() > 0
        return self._cov_matched

def main(args=None) -> int:
    return run_node(EstimatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
