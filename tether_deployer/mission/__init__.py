"""The mission's rules, each written once: no ROS, no integrator.

Every integrator (flight.simulate in continuous time, flight.plant's sampled stepper, flight.batch's
vectorized one) and every node takes its rules from here (docs/architecture.md):

  rules.py       every rule of the mission state machine as an object: its condition (a kernel
                 on a float or an array), direction, terminal flag and transition; the reel-rate
                 laws by name (control_law); the end statuses
  machine.py     MissionMachine: all the mission state (phase, hold, armed, released,
                 librations, end status), and how an integrator drives the rules
  swing.py       the swing law dl0/dt = -lambda alpha_dot with its clamp, and the hold latch
  librations.py  turning points (sign changes of alpha_dot) and the libration count
  phases.py      the deployment phases and the hand-over into the swing law (MissionSequencer)
  evidence.py    which tether states count as evidence: valid, in sequence, physically possible
  release.py     arming and the release crossing (ReleaseTrigger), with the operator's permission
                 and the plant's confirmation (ReleaseLogic)
  separation.py  the actuator's own interlock: the plant releases only at its own vertical
  commands.py    the reel command gate (fresh, in order, one commander) and the reel watchdog
  lockstep.py    the plant's side of the lockstep protocol (wait, resend, missed step)
  reel_feedback.py  which measured reel samples the plant takes (hardware in the loop)

The amplitude estimate is the averaging theory's formula, core.averaging.amplitude_estimate_rad.
"""
