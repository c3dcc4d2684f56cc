"""ROS 2 (rclpy) nodes of tether_deployer: thin; what each node does is its onboard/ class.

    plant          -- the tethered system and its reel (onboard.plant.PlantCore)
    controller     -- the swing law with its hold latch (onboard.controller.ControllerCore)
    release_logic  -- the release trigger and the Separation event (onboard.release_logic)
    estimator      -- the libration estimate from the sensors (onboard.estimator)
    reel_driver    -- an emulated reel motor on /joint_states (onboard.reel_driver)
    runner         -- all three in one process on one executor: run_mission(cfg) -> summary
    recorder       -- every topic into a crash-safe rosbag2 bag (docs/bags.md); its topics and
                      their QoS: record_topics; its bulk take: raw_take
    recorded_mission -- run_recorded_mission: a mission with a recorder beside its nodes
    live_view      -- the topics served to Foxglove; its served topics: view_topics, stamps:
                      cdr_stamp, --foxglove PORT: foxglove_args, mission --foxglove: mission_view
    replay         -- a recorded plant stream published again, its states marked as replayed
    lifecycle      -- the lifecycle base of controller and release logic: every request answered

What the nodes share, one concern a module:
    topics         -- topic names, the frame, the QoS profile of each topic, the time modes
    params         -- parameter declaration and checks (from parameters.yaml, core.schema)
    validation     -- the checks of received messages (check_state, STATE_BOUNDS, state_evidence)
    diagnostics    -- /diagnostics (Diagnostics, diagnostic_status) and throttled warnings
    runtime        -- executors, spin_until, run_node (every node's main()), autostart
    onboard_io     -- messages to the onboard classes' plain data, their actions to ROS

The fault relay and the fault campaign are test tooling, outside the package: faultlab/.
Topics, QoS and the lockstep protocol: docs/interfaces.md. Importing this package does not
import rclpy; importing a node module does.
"""
