"""What each node does, without ROS: one pure class a node (nodes/) feeds and obeys.

Each class takes the time (the plant's, in ns or s, and the wall clock's, in s, as arguments:
never read here) and a received message as plain data, and returns what to do as a list of
actions (onboard.actions): publish, send again, log, report on /diagnostics, notify. The node
converts messages to plain data and back and owns parameters, QoS, publishers, subscribers and
timers; so every decision here is tested without rclpy (test/test_onboard_*.py).

  plant.py          PlantCore: the reel commands after the gate, the lockstep start and
                    steps, the reel feedback's life cycle, slack and saturation bookkeeping,
                    the parameter changes' effects (set_params), the summary file
  controller.py     ControllerCore: the stale-state hold and the command for a state
                    (the aiming rule over the phases: command_for_state; the mission's state
                    in a mission.machine.MissionMachine)
  release_logic.py  ReleaseCore: the release logic's input policy (disarm on a lost
                    estimate, stale states) and the Separation's contents
  estimator.py      EstimatorCore: the readings of one state into the published estimate
  reel_driver.py    ReelDriverCore: the driver's clock and its side of the lockstep protocol
  overrides.py      the parameter overrides of a node's --ros-args, and the first one it does
                    not declare (nodes.runtime.run_node refuses to start on it)
"""
