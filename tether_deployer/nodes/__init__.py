"""ROS 2 (rclpy) nodes of tether_deployer: thin wrappers around tether_deployer.core.

    plant          -- the tethered system and its reel (core.plant.PlantSimulator)
    controller     -- the swing law with its hold latch (mission.swing.SwingController)
    release_logic  -- the release trigger and the Separation event (mission.release.ReleaseLogic)
    runner         -- all three in one process on one executor: run_mission(cfg) -> summary

What the nodes share, one concern a module:
    topics         -- topic names, the frame, the QoS profile of each topic, the time modes
    params         -- parameter declaration (descriptors from core.schema) and checks
    validation     -- the checks of received messages (check_state, STATE_BOUNDS)
    diagnostics    -- /diagnostics (Diagnostics, diagnostic_status) and throttled warnings
    runtime        -- executors, spin_until, run_node (every node's main()), autostart

The fault relay and the fault campaign are test tooling, outside the package: faultlab/.
Topics, QoS and the lockstep protocol: docs/interfaces.md. Importing this package does not
import rclpy; importing a node module does.
"""
