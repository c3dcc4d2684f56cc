"""ROS 2 (rclpy) nodes of tether_deployer: thin wrappers around tether_deployer.core.

    plant          -- the tethered system and its reel (flight.plant.PlantSimulator)
    controller     -- the swing law with its hold latch (mission.swing.SwingController)
    release_logic  -- the release trigger and the Separation event (mission.release.ReleaseLogic)
    runner         -- all three in one process on one executor: run_mission(cfg) -> summary
    recorder       -- every topic into a crash-safe rosbag2 bag (docs/bags.md)
    replay         -- a recorded plant stream published again, its states marked as replayed
    lifecycle      -- the lifecycle base of controller and release logic: every request answered

What the nodes share, one concern a module:
    topics         -- topic names, the frame, the QoS profile of each topic, the time modes
    params         -- parameter declaration and checks (from parameters.yaml, core.schema)
    validation     -- the checks of received messages (check_state, STATE_BOUNDS, state_evidence)
    diagnostics    -- /diagnostics (Diagnostics, diagnostic_status) and throttled warnings
    runtime        -- executors, spin_until, run_node (every node's main()), autostart

The fault relay and the fault campaign are test tooling, outside the package: faultlab/.
Topics, QoS and the lockstep protocol: docs/interfaces.md. Importing this package does not
import rclpy; importing a node module does.
"""
