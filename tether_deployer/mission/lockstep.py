"""The plant's side of the lockstep protocol (docs/interfaces.md), as a state machine.

State k is published, and the plant waits for the command that answers it (state_step == k).
Unanswered for resend_s of wall time, the state is published again, up to `resends` times; then
the plant steps without an answer (a missed step, which the reel watchdog counts). So a given
fault pattern gives the same simulated mission however slow the answers are.
"""

from __future__ import annotations

RESEND = "resend"  # publish the current state again
STEP_UNANSWERED = "step_unanswered"  # step without an answer: a missed step


class LockstepProtocol:
    def __init__(self, resends: int, resend_s: float):
        self.resends_allowed = resends
        self.resend_s = resend_s
        self.started = False
        self.awaiting = False  # a state is published and waits for its command
        self.resent = 0  # resends of the current state
        self.resends = 0  # resends in all
        self.missed_steps = 0
        self._published_wall = 0.0

    def published(self, wall_s: float, done: bool) -> None:
        """A new state went out (done: the mission ends with it, nothing to wait for)."""
        self.started = True
        self.awaiting = not done
        self.resent = 0
        self._published_wall = wall_s

    def answers(self, state_step: int, current_step: int) -> bool:
        """The command answers the state the plant waits for."""
        return self.awaiting and state_step == current_step

    def stepped(self) -> None:
        """The plant stepped (answered or not): nothing is awaited until the next publish."""
        self.awaiting = False
        self.resent = 0

    def tick(self, wall_s: float) -> str | None:
        """What to do now: RESEND, STEP_UNANSWERED or nothing."""
        if not self.awaiting or wall_s - self._published_wall <= self.resend_s:
            return None
        if self.resent < self.resends_allowed:
            self.resent += 1
            self.resends += 1
            self._published_wall = wall_s
            return RESEND
        self.missed_steps += 1
        return STEP_UNANSWERED
