"""The reel driver node's behaviour without ROS: ReelDriverCore (nodes.reel_driver is its ROS
side): an emulated reel motor (core.reel_motor.ReelMotor) on the plant's time.

Commands pass mission.commands.CommandGate (fresh against the driver's clock, ordered, one
commander; a refused hold is still applied). MODE_RATE follows the rate (clamped to the rate
limit, counted), MODE_HOLD brakes to rest at the deceleration limit; a non-finite rate, an
unknown mode and MODE_BRAKE (the friction-brake payout needs the tether's dynamics, which the
emulator does not have) are held and counted. A ros2_control command (a rate without stamp or
sequence) has no gate. Its own watchdog (mission.commands.ReelWatchdog): no valid command for
command_timeout_periods control periods of the plant's time engages the brake; the next valid
command releases it.

The driver's clock: the model runs on the plant's time, never on its own.
- lockstep (the driver's side of the protocol): the driver waits at the time t_k of the
  plant's newest state. When it has both state k (the tension for the torque limit) and the
  command answering it (stamp t_k), it advances the model by one control period and publishes
  the sample stamped t_{k+1} = t_k + dt. No command after the plant's lockstep_resends resends
  of state k: it steps without one (the last command held, a period for the watchdog). A state
  resent after the driver stepped is answered with the same sample again; the newest sample
  also goes out every 1 / publish_rate_hz of wall time while the driver waits. It joins the loop
  once its command subscription has matched a commander (commander_count > 0, then for good):
  before, it publishes no sample and steps no state unanswered.
- realtime: the node's timer (tick) advances the model to the plant's time estimated from
  /clock (the newest /clock plus the wall time since, times speedup, at most one control period
  ahead); commands act on arrival, and with publish_on_command (and latency_s 0) a sample goes
  out at once. The watchdog counts control periods of that time from where the driver first
  learns the plant's time (a state or /clock).
sync_from_state: a driver that starts behind the plant (restarted) takes the reel length, rate
and time from the first state it sees.

Latency: for the first command answering each state, the wall time from the driver's receipt
of that state to the first sample published after the command acted (after latency_s).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from ..core.reel import MODE_HOLD, MODE_RATE
from ..core.reel_motor import ReelMotor
from ..mission.commands import CommandGate, ReelWatchdog
from .actions import DIAG_OK, DIAG_WARN, INFO, PUBLISH, REPORT, WARNING, Log, Status
from .state import PlantState

LATENCY_KEEP = 1_000_000  # latencies kept for the percentiles


class ReelDriverCore:
    """See the module docstring. params: the node's parameter values by name (speedup,
    lockstep_resends, publish_rate_hz, publish_on_command, sync_from_state,
    command_stale_periods, command_timeout_periods, command_timeout_s); commander_count(): the
    publishers the command subscription has matched (asked until it is one)."""

    def __init__(self, motor: ReelMotor, dt: float, params, *, lockstep: bool, wall_s: float,
                 commander_count: Callable[[], int]):
        self.params = params
        self.lockstep = lockstep
        self.motor = motor
        self.dt = dt
        self.dt_ns = round(dt * 1e9)
        self.gate = CommandGate(dt, params["command_stale_periods"])
        # Powered up with the brake on, released by the first valid command (not a trip).
        self.watchdog = ReelWatchdog(params["command_timeout_periods"],
                                     params["command_timeout_s"], wall_s, start_holding=True)
        self.motor.engage_brake()
        self.counts = {"accepted": 0, "refused": 0, "late": 0, "invalid": 0, "clamped": 0,
                       "unanswered_steps": 0, "samples": 0, "syncs": 0}
        self.last_refusal = ""
        self.latencies: list[float] = []
        self.t_ns = 0  # the model's time (lockstep: where the driver waits)
        self.tension_n = 0.0
        self.synced = False
        self._commander_count = commander_count
        self.hears_commander = not lockstep  # lockstep: once a commander is matched
        # lockstep
        self.state_ns: int | None = None  # stamp of the newest state seen
        self.receipts = 0  # receipts of that state
        self.answer = None  # the command answering the state at t_ns: (mode, rate, stamp)
        self.last_step_wall = wall_s
        self._stepped = False
        # realtime
        self.clock_anchor: tuple[int, float] | None = None  # (newest /clock [ns], wall then)
        self.period_ns = 0  # model time up to which the watchdog counted periods
        # latency: the wall time each state stamp was first received, and commands waiting for
        # the first sample that shows them: (model time it acts [ns], state receipt wall)
        self._state_rx: dict[int, float] = {}
        self._rx_newest_ns = -1
        self._waiting: list[tuple[int, float]] = []
        self._out: list = []

    def _take(self) -> list:
        out, self._out = self._out, []
        return out

    def published(self, wall_s: float) -> None:
        """The node published the sample of now (t_ns) at wall_s: the latencies it shows."""
        self.counts["samples"] += 1
        if self._stepped:
            self.last_step_wall, self._stepped = wall_s, False
        if self._waiting:
            keep = []
            for due_ns, rx_wall in self._waiting:
                if due_ns <= self.t_ns:
                    if len(self.latencies) < LATENCY_KEEP:
                        self.latencies.append(wall_s - rx_wall)
                else:
                    keep.append((due_ns, rx_wall))
            self._waiting = keep

    def diagnostics(self, name: str, latency: dict) -> list[Status]:
        """The reel's status and the latency's (latency: n, p50_ms, p99_ms, max_ms)."""
        m, w, counts = self.motor, self.watchdog, self.counts
        if w.holding:
            level, text = DIAG_WARN, "watchdog: no valid command, brake engaged"
        else:
            level, text = DIAG_OK, "following commands"
        reel = Status(f"{name}: reel", level, text, {
            "time_s": self.t_ns * 1e-9, "length_m": m.length_m, "rate_mps": m.rate_mps,
            "setpoint_rate_mps": m.setpoint.rate_mps, "brake_engaged": m.brake_engaged,
            "watchdog_trips": w.trips, "watchdog_holding": w.holding,
            "commands_accepted": counts["accepted"], "commands_refused": counts["refused"],
            **{f"commands_refused_{kind}": n for kind, n in self.gate.refused.items()},
            "commands_late": counts["late"], "invalid_commands": counts["invalid"],
            "clamped_commands": counts["clamped"], "unanswered_steps": counts["unanswered_steps"],
            "samples_published": counts["samples"], "syncs": counts["syncs"],
            "torque_limited_s": m.torque_limited_s, "last_refusal": self.last_refusal})
        return [reel, Status(f"{name}: latency", DIAG_OK, (
            f"state -> sample p50 {latency['p50_ms']:.3f} ms" if latency["n"]
            else "no commands yet"), {k: ("" if v is None else v) for k, v in latency.items()})]

    # -- commands ------------------------------------------------------------------------------
    def on_command(self, stamp_ns: int, sequence: int, mode: int, rate: float,
                   wall_s: float) -> list:
        """A ReelCommand (its publishers already counted into gate.commanders)."""
        if self.lockstep:
            refused = self.gate.check(stamp_ns, sequence, self.t_ns)
        else:  # the estimate of the plant's time may be up to one period behind
            refused = self.gate.check(stamp_ns, sequence, self.estimated_ns(wall_s), self.dt_ns)
        if not refused and self.lockstep and (stamp_ns != self.t_ns or self.answer is not None):
            self.counts["late"] += 1  # a resend's second answer, or one for a state gone by
            return []
        if refused:
            self.counts["refused"] += 1
            self.last_refusal = refused
            if mode == MODE_HOLD:
                self.motor.command_hold(self.t_ns * 1e-9)  # a hold is always safe
            return [Log(WARNING, f"reel command {sequence} refused: {refused}", "refused")]
        self._accept(mode, rate, stamp_ns, wall_s)
        return self._take()

    def on_rate(self, data: list[float], topic: str, wall_s: float) -> list:
        """A ros2_control command (Float64MultiArray data, on topic)."""
        rate = data[0] if len(data) == 1 else math.nan
        if self.gate.commanders > 1:
            self.counts["refused"] += 1
            self.last_refusal = f"{self.gate.commanders} publishers on {topic}"
            self.motor.command_hold(self.t_ns * 1e-9)
            return []
        if self.lockstep:
            # No stamp: the answer to the newest state, if the driver waits at it.
            if self.state_ns != self.t_ns or self.answer is not None:
                self.counts["late"] += 1
                return []
            self._accept(MODE_RATE, rate, self.t_ns, wall_s)
        else:
            self._accept(MODE_RATE, rate, self.estimated_ns(wall_s), wall_s)
        return self._take()

    def _accept(self, mode: int, rate: float, stamp_ns: int, wall_s: float) -> None:
        """A command that passed the gate: lockstep: the answer (applied at the step);
        realtime: applied now."""
        self.counts["accepted"] += 1
        if not self.lockstep:
            self.period_ns = self.estimated_ns(wall_s)
            if self.counts["accepted"] == 1:
                self._state_rx.clear()  # the loop closes now: the start-up wait is no latency
        if self.watchdog.valid_command(wall_s):
            self.motor.release_brake()
            what = "reel commands resumed" if self.watchdog.trips else "first reel command"
            self._out += [Log(INFO, f"{what} at t = {self.t_ns * 1e-9:.3f} s: brake released"),
                          REPORT]
        if self.lockstep:
            self.answer = (mode, rate, stamp_ns)
            self._try_step(wall_s)
        else:
            self._sync_realtime_time(wall_s)
            self._apply(mode, rate, stamp_ns)
            if self.params["publish_on_command"] and self.motor.params.latency_s == 0.0:
                self._out.append(PUBLISH)

    def _apply(self, mode: int, rate: float, stamp_ns: int) -> None:
        at_s = self.t_ns * 1e-9
        if mode == MODE_RATE and math.isfinite(rate):
            if self.motor.command_rate(rate, at_s):
                self.counts["clamped"] += 1
                self._out.append(Log(WARNING, f"reel command {rate:g} m/s beyond the limit: "
                                              "clamped", "clamp"))
        else:
            if mode != MODE_HOLD:
                self.counts["invalid"] += 1
                self._out.append(Log(WARNING, f"reel command mode {mode}, rate {rate}: not "
                                              "followed, holding the reel", "invalid"))
            self.motor.command_hold(at_s)
        rx = self._state_rx.pop(stamp_ns, None)  # the first command answering the state
        if rx is not None:
            due = self.t_ns + round(self.motor.params.latency_s * 1e9)
            self._waiting.append((due, rx))

    # -- the plant's time ------------------------------------------------------------------------
    def on_state(self, state: PlantState, wall_s: float) -> list:
        """A tether/state: the tension, the plant's time, the lockstep step."""
        stamp_ns = state.stamp_ns
        if math.isfinite(state.tension_n):
            self.tension_n = max(0.0, state.tension_n)
        if stamp_ns > self._rx_newest_ns:  # a new state (not a resend)
            self._rx_newest_ns = stamp_ns
            if len(self._state_rx) > 256:
                self._state_rx.clear()
            self._state_rx[stamp_ns] = wall_s
        if not self.synced:
            self.synced = True
            self._sync(state)
        if not self.lockstep:
            self._anchor(stamp_ns, wall_s)
            return self._take()
        if stamp_ns == self.t_ns - self.dt_ns:  # the plant did not get the answer: again
            self._out.append(PUBLISH)
            return self._take()
        if stamp_ns != self.state_ns:
            self.state_ns, self.receipts = stamp_ns, 0
        self.receipts += 1
        if stamp_ns == self.t_ns:
            if (self.answer is None and self.receipts > self.params["lockstep_resends"]
                    and self.commander_matched()):
                self._step(True, wall_s)
            else:
                self._try_step(wall_s)
        return self._take()

    def _sync(self, state: PlantState) -> None:
        """A driver behind the plant (a restart) takes the plant's reel and time."""
        stamp_ns = state.stamp_ns
        if not self.params["sync_from_state"] or stamp_ns <= self.t_ns:
            return
        length, rate = state.reel_length_m, state.reel_rate_mps
        if not (math.isfinite(length) and math.isfinite(rate)):
            return
        m = self.motor
        m.length_m, m.rate_mps, m.setpoint.rate_mps = float(length), float(rate), float(rate)
        m.t_s = stamp_ns * 1e-9
        self.t_ns = stamp_ns
        if self.answer is not None and self.answer[2] != stamp_ns:
            # lockstep: a command taken before the driver knew the plant's time answers a
            # state gone by (the gate had only the driver's own time to judge it by)
            self.answer = None
            self.counts["late"] += 1
        self.counts["syncs"] += 1
        self._out.append(Log(WARNING, f"synced to the plant: t = {stamp_ns * 1e-9:.3f} s, reel "
                                      f"length {length:.3f} m, rate {rate:.4f} m/s"))

    def _try_step(self, wall_s: float) -> None:
        if self.answer is not None and self.state_ns == self.t_ns:
            self._step(False, wall_s)

    def _step(self, unanswered: bool, wall_s: float) -> None:
        """Lockstep: one control period from t_ns, then the sample stamped t + dt."""
        if unanswered:
            self.counts["unanswered_steps"] += 1
            self.watchdog.period_without_command()
            if self.watchdog.tripped(None):
                self._trip()
        else:
            mode, rate, stamp_ns = self.answer
            self._apply(mode, rate, stamp_ns)
        self.answer = None
        self.motor.advance(self.dt, self.tension_n)
        self.t_ns += self.dt_ns
        self.motor.t_s = self.t_ns * 1e-9
        self.last_step_wall = wall_s
        self._stepped = True  # published(): the step's wall time is the sample's
        self._out.append(PUBLISH)

    def _trip(self) -> None:
        self.motor.engage_brake()
        self._out += [Log(WARNING, f"watchdog: no valid reel command for "
                                   f"{self.watchdog.unanswered} control periods at t = "
                                   f"{self.t_ns * 1e-9:.3f} s: brake engaged"), REPORT]

    def on_clock(self, clock_ns: int, wall_s: float) -> None:
        self._anchor(clock_ns, wall_s)

    def _anchor(self, stamp_ns: int, wall_s: float) -> None:
        """Realtime: the plant's time is stamp_ns now (from /clock or a newer tether/state: the
        state a command answers may come before its /clock). The first one is where the
        driver learns the plant's time: its watchdog counts control periods from there (the
        time before it is not time without commands; a command taken before it tripped the
        watchdog at start-up for every period from 0 to the plant's time)."""
        if self.clock_anchor is None:
            self.period_ns = max(self.period_ns, stamp_ns)
        if self.clock_anchor is None or stamp_ns > self.clock_anchor[0]:
            self.clock_anchor = (stamp_ns, wall_s)

    def estimated_ns(self, wall_s: float) -> int:
        """Realtime: the plant's time now, from /clock (at most one period ahead of it)."""
        if self.clock_anchor is None:
            return self.t_ns
        clock_ns, wall = self.clock_anchor
        ahead = (wall_s - wall) * self.params["speedup"] * 1e9
        return max(self.t_ns, clock_ns + min(round(ahead), self.dt_ns))

    def _sync_realtime_time(self, wall_s: float) -> None:
        t_ns = self.estimated_ns(wall_s)
        if t_ns > self.t_ns:
            self.motor.advance_to(t_ns * 1e-9, self.tension_n)
            self.t_ns = t_ns

    def commander_matched(self) -> bool:
        """Lockstep: the driver takes part in the loop only once its command subscription has
        matched a commander (then for good: a commander that goes away later is a silent one).
        Before, a command could not reach it (a volatile topic: one published before the match
        is lost for this driver, though the plant got it), so it publishes no sample (the plant
        does not start without one) and steps no state without its answer: else, on a loaded
        machine, the mission started with commands the driver never heard and the reel stayed
        braked for the first steps while the plant's resends counted them unanswered (the
        hand-over came those steps late)."""
        if not self.hears_commander and self._commander_count() > 0:
            self.hears_commander = True
        return self.hears_commander

    def tick(self, wall_s: float) -> list:
        """The node's timer (1 / publish_rate_hz of wall time)."""
        if self.lockstep:
            if (wall_s - self.last_step_wall >= 1.0 / self.params["publish_rate_hz"]
                    and self.commander_matched()):
                self._out.append(PUBLISH)  # waiting: the newest sample again
            return self._take()
        # The watchdog counts control periods of the plant's time (as the plant's own does): a
        # driver starved of CPU together with the plant does not trip on commands it has not
        # had the time to read.
        t_ns = self.estimated_ns(wall_s)
        while t_ns - self.period_ns >= self.dt_ns:
            self.period_ns += self.dt_ns
            self.watchdog.period_without_command()
        if self.watchdog.tripped(wall_s):
            self._trip()
        self._sync_realtime_time(wall_s)
        self._out.append(PUBLISH)
        return self._take()
