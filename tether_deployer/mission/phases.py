"""The mission's phases: deployment (static or dynamic), the hand-over, then the swing law.

The laws of each phase are in core.deployment (static law, brake stage) and mission.swing (the
swing law and its hold latch); this module decides which one commands, on sampled states. The
thresholds are mission.rules.DEPLOYED's; in continuous time mission.machine.MissionMachine
applies the same laws and thresholds (flight.simulate locates DEPLOYED as an event). The phase,
the stage's start, the hand-over and their records are the MissionMachine's (its transitions
stage_ends and end_handover): the sequencer keeps none of its own.
"""

from __future__ import annotations

from typing import NamedTuple

from ..core.deployment import (
    brake_stage_force_n,
    handover_weight,
    static_law_rate_mps,
)
from ..core.reel import MODE_BRAKE, MODE_HOLD, MODE_RATE, braking_rate_mps
from . import rules as _rules
from .machine import PHASE_BRAKE, PHASE_HANDOVER, PHASE_STATIC, PHASE_SWING, MissionMachine
from .swing import SwingController, controller_for


class Command(NamedTuple):
    """One reel command: mode (core.reel MODE_RATE / MODE_HOLD / MODE_BRAKE), the rate [m/s]
    in MODE_RATE and the brake force [N] in MODE_BRAKE (a tuple: one per control step)."""

    mode: int
    reel_rate_mps: float = 0.0
    brake_force_n: float = 0.0

    @property
    def hold(self) -> bool:
        return self.mode == MODE_HOLD


__all__ = ["PHASE_BRAKE", "PHASE_HANDOVER", "PHASE_STATIC", "PHASE_SWING", "Command",
           "MissionSequencer"]


class MissionSequencer:
    """The controller's phases on sampled states: deployment (cfg.deployment), hand-over, then
    the swing law with its hold latch (mission.swing.SwingController). What the controller node
    and flight.plant.run_sampled_mission run; flight.simulate applies the same laws in continuous
    time.

    command() takes one sample (SI: time [s], the TetherState quantities) and returns a Command.
    Phase changes happen on the first sample past their threshold: the brake stage when the reel
    length reaches deploy_stage1_length_m - handover_length_m, the hand-over at
    initial_length_m - handover_length_m.
    """

    def __init__(self, cfg, swing: SwingController | None = None,
                 machine: MissionMachine | None = None):
        """machine: the mission's state (a new MissionMachine(cfg) if None; swing's own if a
        swing controller is given: the two share it)."""
        self.cfg = cfg
        self.omega = cfg.orbit.mean_motion_rad_s
        self.mu = cfg.orbit.mu_m3_s2
        if swing is not None:
            if machine is not None and machine is not swing.machine:
                raise ValueError("MissionSequencer: the swing controller keeps its latch in "
                                 "another MissionMachine")
            machine = swing.machine
        self.machine = machine if machine is not None else MissionMachine(cfg)
        self.swing = swing or controller_for(cfg, self.machine)  # the law cfg.control_law names

    @property
    def phase(self) -> str:
        return self.machine.phase

    @property
    def stage_start(self) -> tuple[float, float] | None:
        """The brake stage's start: reel length, speed (the machine's)."""
        return self.machine.stage_start

    @property
    def handover(self) -> tuple[float, float] | None:
        """The hand-over's start: time, reel rate (the machine's)."""
        return self.machine.handover

    def _enter(self, phase: str, time_s: float, reel_length_m: float,
               reel_rate_mps: float) -> None:
        record = {"phase": phase, "time_s": time_s, "reel_length_m": reel_length_m,
                  "reel_rate_mps": reel_rate_mps}
        if phase == PHASE_SWING:
            self.machine.end_handover(record)
        else:
            self.machine.stage_ends(time_s, reel_length_m, reel_rate_mps, record)

    def record(self, phase: str) -> dict | None:
        """The transition into phase (the machine's record of it), or None."""
        m = self.machine
        return {PHASE_BRAKE: m.stage1, PHASE_HANDOVER: m.deployed,
                PHASE_SWING: m.handed_over}.get(phase)

    def _static_rate(self, reel_length_m: float) -> float:
        return static_law_rate_mps(self.cfg, self.omega, reel_length_m)

    def _deployment_rate(self, time_s: float, reel_length_m: float) -> float:
        """During the hand-over: what the deployment alone would command now."""
        if self.cfg.deployment == "static":
            return self._static_rate(reel_length_m)
        t0, rate0 = self.handover
        return braking_rate_mps(rate0, self.cfg.deploy_accel_mps2, time_s - t0)

    def command(self, time_s: float, reel_length_m: float, reel_rate_mps: float, alpha: float,
                alpha_rate: float, length_m: float, length_rate_mps: float,
                theta_dot: float, orbit_radius_m: float, amplitude_rad: float,
                hold_reached: bool | None = None, tension_n: float | None = None,
                out_of_plane: tuple[float, float] | None = None) -> Command:
        """The command for one sample. tension_n (the load cell) and out_of_plane ((angle,
        rate) [rad, rad/s], None where nothing measures it) reach only a sampled law
        (mission.rules.SampledInputs; the swing law reads neither)."""
        cfg = self.cfg
        if not self.swing.enabled:
            return Command(MODE_HOLD)  # disabled: hold the reel in every phase
        if self.phase == PHASE_STATIC:
            if not _rules.DEPLOYED.reached(cfg, "static", reel_length_m):
                return Command(MODE_RATE, self._static_rate(reel_length_m))
            self._enter(self.machine.next_phase, time_s, reel_length_m, reel_rate_mps)
        if self.phase == PHASE_BRAKE:
            if not _rules.DEPLOYED.reached(cfg, "brake", reel_length_m):
                force = brake_stage_force_n(cfg, self.stage_start, reel_length_m,
                                            self.mu / orbit_radius_m**3, theta_dot, alpha,
                                            alpha_rate, length_m, length_rate_mps)
                return Command(MODE_BRAKE, brake_force_n=force)
            self._enter(PHASE_HANDOVER, time_s, reel_length_m, reel_rate_mps)
        if getattr(self.swing, "sampled", False):  # a law with a state (mission.taut)
            beta, beta_rate = out_of_plane or (None, None)
            hold, law = self.swing.command(alpha_rate, amplitude_rad, hold_reached,
                                           _rules.SampledInputs(
                time_s, alpha, alpha_rate, reel_length_m, reel_rate_mps, theta_dot,
                self.mu / orbit_radius_m**3, tension_n, beta, beta_rate))
        else:
            hold, law = self.swing.command(alpha_rate, amplitude_rad, hold_reached)
        if hold:
            return Command(MODE_HOLD)
        if self.phase == PHASE_HANDOVER:
            w = handover_weight(time_s - self.handover[0], cfg.handover_s)
            if w >= 1.0:
                self._enter(PHASE_SWING, time_s, reel_length_m, reel_rate_mps)
            else:
                law = (1.0 - w) * self._deployment_rate(time_s, reel_length_m) + w * law
        return Command(MODE_RATE, law)
