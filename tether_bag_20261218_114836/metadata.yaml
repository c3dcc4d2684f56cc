rosbag2_bagfile_information:
  version: 8
  storage_identifier: mcap
  duration:
    nanoseconds: 0
  starting_time:
    nanoseconds_since_epoch: 0
  message_count: 0
  topics_with_message_count:
  - topic_metadata:
      name: /tether/state
      type: tether_deployer_msgs/msg/TetherState
      serialization_format: cdr
      offered_qos_profiles: "- history: 1\n  depth: 10\n  reliability: 1\n  durability:\
        \ 2\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n\
        \    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n\
        \    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions:\
        \ false"
      type_description_hash: RIHS01_25720e329b0bd6f51b8945a7657f97b36d53cdf791a9358876cf60235a759261
    message_count: 0
  - topic_metadata:
      name: /tether/capsule_position
      type: geometry_msgs/msg/PointStamped
      serialization_format: cdr
      offered_qos_profiles: "- history: 1\n  depth: 10\n  reliability: 1\n  durability:\
        \ 2\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n\
        \    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n\
        \    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions:\
        \ false"
      type_description_hash: RIHS01_4c0296af86e01e562e9e0405d138a01537247580076c58ea38d7923ac1045897
    message_count: 0
  - topic_metadata:
      name: /tether/tension
      type: geometry_msgs/msg/Vector3Stamped
      serialization_format: cdr
      offered_qos_profiles: "- history: 1\n  depth: 10\n  reliability: 1\n  durability:\
        \ 2\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n\
        \    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n\
        \    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions:\
        \ false"
      type_description_hash: RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a
    message_count: 0
  - topic_metadata:
      name: /tether/shape
      type: visualization_msgs/msg/Marker
      serialization_format: cdr
      offered_qos_profiles: "- history: 1\n  depth: 1\n  reliability: 1\n  durability:\
        \ 2\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n\
        \    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n\
        \    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions:\
        \ false"
      type_description_hash: RIHS01_45b13ccf791f225962bf74e746f9644518855d783a6f42ba0cc14fde2b4f3ce0
    message_count: 0
  - topic_metadata:
      name: /reel/command
      type: tether_deployer_msgs/msg/ReelCommand
      serialization_format: cdr
      offered_qos_profiles: "- history: 1\n  depth: 10\n  reliability: 1\n  durability:\
        \ 2\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n\
        \    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n\
        \    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions:\
        \ false"
      type_description_hash: RIHS01_d910bbad3020587468938d838ee348ea4d6760b52171ba736b6b8fe04fadfdad
    message_count: 0
  - topic_metadata:
      name: /separation
      type: tether_deployer_msgs/msg/Separation
      serialization_format: cdr
      offered_qos_profiles: "- history: 1\n  depth: 1\n  reliability: 1\n  durability:\
        \ 1\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n\
        \    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n\
        \    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions:\
        \ false"
      type_description_hash: RIHS01_5184b924dba11620f8cbc01412ed59516f710077d24c35bf6a30a51bab1a2fae
    message_count: 0
  - topic_metadata:
      name: /clock
      type: rosgraph_msgs/msg/Clock
      serialization_format: cdr
      offered_qos_profiles: "- history: 1\n  depth: 1\n  reliability: 2\n  durability:\
        \ 2\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n\
        \    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n\
        \    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions:\
        \ false"
      type_description_hash: RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
    message_count: 0
  - topic_metadata:
      name: /diagnostics
      type: diagnostic_msgs/msg/DiagnosticArray
      serialization_format: cdr
      offered_qos_profiles: "- history: 1\n  depth: 10\n  reliability: 1\n  durability:\
        \ 2\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n\
        \    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n\
        \    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions:\
        \ false"
      type_description_hash: RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e
    message_count: 0
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - tether_bag_20261218_114836.mcap
  files:
  - path: tether_bag_20261218_114836.mcap
    starting_time:
      nanoseconds_since_epoch: 0
    duration:
      nanoseconds: 0
    message_count: 0
  custom_data:
    tether_deployer/mission_config: '{"model": "reduced", "lambda_m": 750.0, "initial_amplitude_deg":
      40.0, "initial_length_m": 25000.0, "target_amplitude_deg": 74.5, "release_after_librations":
      0, "capsule_mass_kg": 6.0, "orbit_radius_m": 6645000.0, "eccentricity": 0.0,
      "initial_true_anomaly_deg": 0.0, "tether_stiffness_n": 19635.0, "tether_damping_n_s":
      10000.0, "reel_rate_max_mps": 3.0, "reel_accel_max_mps2": 0.05, "reel_length_min_m":
      100.0, "reel_length_max_m": 60000.0, "control_rate_hz": 1.0, "time_limit_orbits":
      0.05, "deployment": "none", "deploy_start_length_m": 500.0, "deploy_rate_gain":
      0.3, "deploy_approach_gain": 0.5, "handover_length_m": 50.0, "handover_s": 600.0,
      "deploy_stage1_length_m": 3400.0, "deploy_speed_max_mps": 8.0, "deploy_accel_mps2":
      0.005, "deploy_brake_gain_per_s": 0.05, "brake_force_min_n": 0.01, "brake_force_max_n":
      5.0, "capsule_drag_coefficient": 0.92, "capsule_reference_area_m2": 0.12566370614359174,
      "capsule_nose_radius_m": 0.2, "atmosphere_model": "us1976", "atmosphere_density_scale":
      1.0, "descent_gravity": "j2", "orbit_inclination_deg": 62.9, "orbit_raan_deg":
      0.0, "initial_argument_of_latitude_deg": 0.0, "release_rule": "amplitude", "target_perigee_altitude_m":
      0.0, "perigee_prediction_period_s": 10.0, "state_source": "truth", "sensor_seed":
      0, "sensor_reel_length_rate_hz": 0.0, "sensor_reel_length_noise_m": 0.0, "sensor_reel_length_bias_walk_m_per_sqrt_s":
      0.0, "sensor_reel_length_quantum_m": 0.0, "sensor_reel_length_max_m": 0.0, "sensor_reel_length_latency_s":
      0.0, "sensor_reel_length_dropout": 0.0, "sensor_reel_rate_rate_hz": 0.0, "sensor_reel_rate_noise_mps":
      0.0, "sensor_reel_rate_bias_walk_mps_per_sqrt_s": 0.0, "sensor_reel_rate_quantum_mps":
      0.0, "sensor_reel_rate_max_mps": 0.0, "sensor_reel_rate_latency_s": 0.0, "sensor_reel_rate_dropout":
      0.0, "sensor_tension_rate_hz": 0.0, "sensor_tension_noise_n": 0.0, "sensor_tension_bias_walk_n_per_sqrt_s":
      0.0, "sensor_tension_quantum_n": 0.0, "sensor_tension_max_n": 0.0, "sensor_tension_latency_s":
      0.0, "sensor_tension_dropout": 0.0, "sensor_exit_angle_rate_hz": 0.0, "sensor_exit_angle_noise_rad":
      0.0, "sensor_exit_angle_bias_walk_rad_per_sqrt_s": 0.0, "sensor_exit_angle_quantum_rad":
      0.0, "sensor_exit_angle_max_rad": 0.0, "sensor_exit_angle_latency_s": 0.0, "sensor_exit_angle_dropout":
      0.0, "sensor_gnss_rate_hz": 0.0, "sensor_gnss_noise_m": 0.0, "sensor_gnss_bias_walk_m_per_sqrt_s":
      0.0, "sensor_gnss_quantum_m": 0.0, "sensor_gnss_max_m": 0.0, "sensor_gnss_latency_s":
      0.0, "sensor_gnss_dropout": 1.0, "estimator_accel_noise_rad2_s3": 1e-14, "estimator_gate_nis":
      16.0, "estimator_divergence_samples": 20, "estimator_taut_tension_n": 0.05,
      "estimator_stale_s": 5.0, "gravity": "linear", "mother_mass_kg": 0.0, "tether_segments":
      20, "tether_linear_density_kg_m": 0.00019, "initial_out_of_plane_deg": 0.0,
      "initial_out_of_plane_rate_deg_s": 0.0}'
    tether_deployer/time_mode: lockstep
  ros_distro: jazzy
