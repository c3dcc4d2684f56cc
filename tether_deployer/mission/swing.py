"""The swing law and its hold latch.

Swing law (paper's eq. [1]): dl0/dt = -lambda * dalpha/dt, clamped to the reel's rate limit.
Above the target amplitude the controller stops pumping and holds the length, so that the
swing does not go over the top.

The law and the latch's condition are the rule objects of mission.rules (the law chosen by
name: rules.control_law); this is their sampled form for the controller.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from . import rules as _rules


def swing_law_rate_mps(alpha_rate: float, lambda_m: float, rate_limit_mps: float) -> float:
    """Reel rate [m/s] of the swing law, positive pays out, clamped to +-rate_limit_mps."""
    return _rules.CONTROL_LAWS["swing"].rate_mps(alpha_rate, lambda_m, rate_limit_mps)


def hold_reached(amplitude_rad: float, target_amplitude_rad: float) -> bool:
    """The hold latch's condition: the amplitude estimate has reached the target."""
    return _rules.HOLD.reached(amplitude_rad, target_amplitude_rad)


def lasting_hold(record, holds: bool, at):
    """The mission's hold (its record) after one more reel command to the attached capsule:
    the start of the hold that lasts, the swing law's latch. holds: the command is a hold; at:
    its record if it starts one. A hold the reel leaves again (a rate or brake command) was
    not the latch: a controller holding for want of a trustworthy state sends the same
    MODE_HOLD. The plant (flight.plant) and a bag's mission (bag.mission) both keep it so."""
    if not holds:
        return None
    return record if record is not None else at


def machine_required(owner: str, machine) -> None:
    """A sampled actor keeps its mission state in a MissionMachine (mission.machine): refuse
    one made without it."""
    if machine is None:
        raise TypeError(f"{owner}: machine= is required (the MissionMachine that holds the "
                        "mission's state)")


@dataclass
class SwingController:
    """Discrete-time swing law with the hold latch (the controller's final phase).

    Once the amplitude estimate reaches target_amplitude_rad the latch holds the reel until
    reset(); while disabled the reel is held too. The latch is the machine's
    (MissionMachine.holding, latch_hold / unlatch_hold): the controller keeps only its gains.
    """

    lambda_m: float
    target_amplitude_rad: float
    rate_limit_mps: float
    enabled: bool = True
    law: object = field(default=None, repr=False)  # mission.rules: None the default law
    machine: object = field(default=None, kw_only=True, repr=False)  # a MissionMachine

    def __post_init__(self):
        machine_required("SwingController", self.machine)
        if self.law is None:
            self.law = _rules.control_law()

    @property
    def holding(self) -> bool:
        """The hold latch (the machine's)."""
        return self.machine.holding

    def command(self, alpha_rate: float, amplitude_rad: float,
                reached: bool | None = None) -> tuple[bool, float]:
        """(hold, reel_rate_mps) answering one state sample. reached: the hold's condition
        from another rule (mission.outcome.PerigeeRule.hold); None: hold_reached."""
        if (hold_reached(amplitude_rad, self.target_amplitude_rad) if reached is None
                else reached):
            self.machine.latch_hold()
        if self.machine.holding or not self.enabled:
            return True, 0.0
        return False, self.law.rate_mps(alpha_rate, self.lambda_m, self.rate_limit_mps)

    def reset(self) -> None:
        self.machine.unlatch_hold()


def controller_for(cfg, machine):
    """The sampled controller of the law cfg.control_law names (mission.rules' registry), its
    latch in machine (a MissionMachine): the law's own controller(cfg, machine) if it is a
    sampled law (mission.taut), else a SwingController over the law."""
    law = _rules.control_law_of(cfg)
    if getattr(law, "sampled", False):
        return law.controller(cfg, machine)
    return SwingController(cfg.lambda_m, cfg.target_amplitude_rad, cfg.reel_rate_max_mps,
                           law=law, machine=machine)
