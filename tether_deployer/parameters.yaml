# The one parameter table of tether_deployer: every key, mission and node alike.
#
# Read once at import by tether_deployer.core.schema (shipped as package data, setup.py);
# generated from it: core.config.MissionConfig (fields, defaults, per-key checks), `--set`,
# every node's ParameterDescriptors and the check of each change (nodes.params), the check of a
# parameter file's node keys, and the parameter tables of docs/interfaces.md
# (`python -m tether_deployer.core.schema --write`). Write a default here and nowhere else.
#
# The rows follow ROS 2's generate_parameter_library:
#   type           double | int | string | bool
#   default_value  the default (a double written with a dot: 1.0e+6, as YAML 1.1 reads it)
#   read_only      at run time, in the nodes that declare it (default true)
#   validation     bounds<>: [lo, hi] (inclusive); gt<> / gt_eq<>: [lo], lt<> / lt_eq<>: [hi];
#                  one_of<>: [[a, b]]; not_empty<>: []
#   description    one line
# and two fields of ours:
#   unit           SI unit of a number ("1": dimensionless; degrees only where the key says)
#   nodes          the nodes that declare the key: a list, or a mapping giving a node its own
#                  default_value or read_only
# Unlike generate_parameter_library's, the sections below are not name prefixes.

# the nodes that take parameters from this table
nodes: [plant, controller, release_logic, estimator, recorder, reel_driver]
# these nodes declare every mission key, read-only (the recorder: the bag holds the config)
every_mission_key: [recorder]

# MissionConfig's keys, in its order: every command (--config, --set) and the nodes listed.
# The rules between keys (e.g. reel_length_max_m > reel_length_min_m) are core.config's.
mission:
  model:
    type: string
    default_value: "full"
    read_only: true
    validation: {one_of<>: [[reduced, full, beads]]}
    nodes: [plant, controller, release_logic]
    description: >-
      dynamics model: reduced (inextensible tether), full (viscoelastic) or beads (lumped-mass
      tether in 3-D, core.beads; exact gravity)
  lambda_m:
    type: double
    unit: "m"
    default_value: 750.0
    read_only: false
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [controller]
    description: "swing-law gain lambda: reel rate = -lambda * alpha_dot"
  initial_amplitude_deg:
    type: double
    unit: "deg"
    default_value: 40.0
    read_only: true
    validation: {gt<>: [0.0], lt<>: [90.0]}
    nodes: [plant]
    description: "initial libration amplitude: start at alpha = +amplitude, alpha_dot = 0"
  initial_length_m:
    type: double
    unit: "m"
    default_value: 25000.0
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [1.0e+7]}
    nodes: [plant, controller, reel_driver]
    description: >-
      initial unstretched tether length l0 (with a deployment: the length it ends at); within
      [reel_length_min_m, reel_length_max_m], < 10 % of orbit_radius_m
  target_amplitude_deg:
    type: double
    unit: "deg"
    default_value: 74.5
    read_only: false
    validation: {gt<>: [0.0], lt<>: [90.0]}
    nodes: [controller, release_logic]
    description: "amplitude at which the reel is held and the release armed"
  release_after_librations:
    type: int
    unit: "1"
    default_value: 0
    read_only: false
    validation: {bounds<>: [0, 100000]}
    nodes: [release_logic]
    description: >-
      also arm the release after this many complete librations; 0 = on the amplitude only (must be 0
      with a deployment)
  capsule_mass_kg:
    type: double
    unit: "kg"
    default_value: 6.0
    read_only: true
    validation: {gt<>: [0.001], lt<>: [1.0e+6]}
    nodes: [plant, controller, release_logic]
    description: "capsule mass"
  # above EARTH_RADIUS_M (core.constants; test_schema checks the bound); 1e8 m: the libration is
  # driven by the Earth's tidal gradient; the Moon's is 5e-4 of it at 1e8 m but 6 % at 1e9 m,
  # and the model has no Moon.
  orbit_radius_m:
    type: double
    unit: "m"
    default_value: 6645000.0
    read_only: true
    validation: {gt<>: [6378137.0], lt_eq<>: [1.0e+8]}
    nodes: [plant, controller, release_logic, estimator]
    description: >-
      semi-major axis of the mother satellite's orbit (above Earth's equatorial radius; up to 1e8 m,
      where the Moon's tidal gradient is still 5e-4 of the Earth's)
  eccentricity:
    type: double
    unit: "1"
    default_value: 0.0
    read_only: true
    validation: {gt_eq<>: [0.0], lt<>: [1.0]}
    nodes: [plant, controller, release_logic, estimator]
    description: "eccentricity of the mother satellite's orbit (its perigee must clear the Earth)"
  initial_true_anomaly_deg:
    type: double
    unit: "deg"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [-360.0, 360.0]}
    nodes: [plant, controller, release_logic]
    description: "initial true anomaly of the mother satellite"
  tether_stiffness_n:
    type: double
    unit: "N"
    default_value: 19635.0
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [1.0e+10]}
    nodes: [plant, controller, release_logic]
    description: "tether axial stiffness EA (full model)"
  tether_damping_n_s:
    type: double
    unit: "N s"
    default_value: 10000.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+10]}
    nodes: [plant, controller, release_logic]
    description: >-
      tether strain-rate damping coefficient C (full model; > 0 with deployment: dynamic)
  reel_rate_max_mps:
    type: double
    unit: "m/s"
    default_value: 3.0
    read_only: false
    validation: {gt<>: [0.0], lt_eq<>: [1000.0]}
    nodes: [plant, controller, release_logic, estimator, reel_driver]
    description: "reel rate limit (both directions)"
  reel_accel_max_mps2:
    type: double
    unit: "m/s^2"
    default_value: 0.05
    read_only: false
    validation: {gt<>: [0.0], lt_eq<>: [1000.0]}
    nodes: [plant, controller, release_logic, reel_driver]
    description: "reel acceleration and brake deceleration limit"
  reel_length_min_m:
    type: double
    unit: "m"
    default_value: 100.0
    read_only: false
    validation: {gt<>: [0.0], lt_eq<>: [1.0e+7]}
    nodes: [plant, controller, release_logic, estimator, reel_driver]
    description: "shortest deployed tether length the reel allows"
  reel_length_max_m:
    type: double
    unit: "m"
    default_value: 60000.0
    read_only: false
    validation: {gt<>: [0.0], lt_eq<>: [1.0e+7]}
    nodes: [plant, controller, reel_driver]
    description: "longest deployed tether length the reel allows; > reel_length_min_m"
  control_rate_hz:
    type: double
    unit: "Hz"
    default_value: 10.0
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [10000.0]}
    nodes: [plant, controller, release_logic, estimator, reel_driver]
    description: >-
      control rate: plant step and controller period are 1 / control_rate_hz of simulated time
  # 1000: the model has no drag; at the default 267 km a satellite lasts weeks, and 1000 orbits
  # are two months there (a mission pumps for a few orbits, a deployment for tens).
  time_limit_orbits:
    type: double
    unit: "1"
    default_value: 10.0
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [1000.0]}
    nodes: [plant]
    description: >-
      give up after this many orbits without release (the model has no drag: 1000 orbits are two
      months in a low orbit)
  # deployment before the final phase (core.deployment): with static or dynamic the mission
  # starts at deploy_start_length_m on the vertical, initial_length_m is where it ends
  deployment:
    type: string
    default_value: "none"
    read_only: true
    validation: {one_of<>: [[none, static, dynamic]]}
    nodes: [plant, controller, release_logic, estimator, reel_driver]
    description: >-
      deployment before the final phase: none, static, or dynamic (YES2-like: the static law to
      stage 1, then payout against the brake)
  deploy_start_length_m:
    type: double
    unit: "m"
    default_value: 500.0
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [1.0e+7]}
    nodes: [plant, controller, release_logic, estimator, reel_driver]
    description: >-
      deployment: start length on the local vertical; within [reel_length_min_m, initial_length_m)
  deploy_rate_gain:
    type: double
    unit: "1"
    default_value: 0.3
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [0.75]}
    nodes: [plant, controller]
    description: "static deployment: dl0/dt = gain * omega * l0 (sin 2 alpha_e = -4/3 gain)"
  deploy_approach_gain:
    type: double
    unit: "1"
    default_value: 0.5
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [1000.0]}
    nodes: [plant, controller]
    description: "static deployment: dl0/dt = gain * omega * (L - l0) near the end"
  handover_length_m:
    type: double
    unit: "m"
    default_value: 50.0
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [1.0e+7]}
    nodes: [plant, controller]
    description: >-
      hand over to the swing law this close to L = initial_length_m; shorter than the deployment
  handover_s:
    type: double
    unit: "s"
    default_value: 600.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, controller]
    description: "blend window of the hand-over"
  deploy_stage1_length_m:
    type: double
    unit: "m"
    default_value: 3400.0
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [1.0e+7]}
    nodes: [plant, controller]
    description: >-
      dynamic deployment: length of the first (static) stage; more than handover_length_m above
      deploy_start_length_m and below initial_length_m
  deploy_speed_max_mps:
    type: double
    unit: "m/s"
    default_value: 8.0
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [1000.0]}
    nodes: [plant, controller, release_logic, estimator]
    description: "dynamic deployment: cruise speed of the brake stage's speed reference"
  deploy_accel_mps2:
    type: double
    unit: "m/s^2"
    default_value: 0.005
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [100.0]}
    nodes: [plant, controller]
    description: "dynamic deployment: speed-up and slow-down of the brake stage's speed reference"
  deploy_brake_gain_per_s:
    type: double
    unit: "1/s"
    default_value: 0.05
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [100.0]}
    nodes: [plant, controller]
    description: "dynamic deployment: speed feedback gain k of the brake"
  brake_force_min_n:
    type: double
    unit: "N"
    default_value: 0.01
    read_only: true
    validation: {bounds<>: [0.0, 10000.0]}
    nodes: [plant, controller]
    description: "least friction force of the reel's brake (it cannot push)"
  brake_force_max_n:
    type: double
    unit: "N"
    default_value: 5.0
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [10000.0]}
    nodes: [plant, controller]
    description: "greatest friction force of the reel's brake; > brake_force_min_n"
  # the entry to the ground (core.descent). Fotino: a 40 cm sphere of 6 kg (docs/delivery.md)
  capsule_drag_coefficient:
    type: double
    unit: "1"
    default_value: 0.92
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [10.0]}
    nodes: [controller, release_logic]
    description: >-
      capsule drag coefficient Cd on the reference area (a sphere in hypersonic continuum flow:
      0.92)
  capsule_reference_area_m2:
    type: double
    unit: "m^2"
    default_value: 0.12566370614359174
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [1000.0]}
    nodes: [controller, release_logic]
    description: "capsule reference (frontal) area A; ballistic coefficient = mass / (Cd A)"
  capsule_nose_radius_m:
    type: double
    unit: "m"
    default_value: 0.2
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [100.0]}
    nodes: [controller, release_logic]
    description: "capsule nose radius for the Sutton-Graves heat flux"
  atmosphere_model:
    type: string
    default_value: "us1976"
    read_only: true
    validation: {one_of<>: [[exponential, us1976]]}
    nodes: [controller, release_logic]
    description: >-
      air density: us1976 (US Standard Atmosphere 1976 to 81 km, ambiance) or exponential (Vallado's
      piecewise fit, 0..1000 km)
  atmosphere_density_scale:
    type: double
    unit: "1"
    default_value: 1.0
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [10.0]}
    nodes: [controller, release_logic]
    description: "factor on the atmosphere's density (solar activity, model error)"
  descent_gravity:
    type: string
    default_value: "j2"
    read_only: true
    validation: {one_of<>: [[point_mass, j2]]}
    nodes: [controller, release_logic]
    description: >-
      gravity below the entry interface: point_mass or j2 (the coast to the interface is Keplerian)
  orbit_inclination_deg:
    type: double
    unit: "deg"
    default_value: 62.9
    read_only: true
    validation: {bounds<>: [0.0, 180.0]}
    nodes: [plant, controller, release_logic]
    description: "inclination of the mother satellite's orbit (Foton-M3: 62.9)"
  orbit_raan_deg:
    type: double
    unit: "deg"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [-360.0, 360.0]}
    nodes: [plant, controller, release_logic]
    description: >-
      longitude of the mother's ascending node at the mission's start (t = 0): its right ascension
      measured from the Greenwich meridian then
  initial_argument_of_latitude_deg:
    type: double
    unit: "deg"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [-360.0, 360.0]}
    nodes: [plant, controller, release_logic]
    description: "the mother's argument of latitude at the start (perigee argument + true anomaly)"
  # sensors, the estimator and the release rule (core.sensors, core.estimation, mission.outcome);
  # the sensor_* keys are named by core.schema.sensor_key (channel, field, unit)
  release_rule:
    type: string
    default_value: "amplitude"
    read_only: true
    validation: {one_of<>: [[amplitude, perigee, landing]]}
    nodes: [controller, release_logic]
    description: >-
      what arms the release (and holds the reel): amplitude (the estimate at target_amplitude_deg)
      or perigee (the reel holds once a crossing ahead is predicted to bring the capsule's perigee
      to target_perigee_altitude_m or lower; the release arms at the crossing whose predicted
      perigee is nearest it) or landing (aims at target_latitude_deg, target_longitude_deg:
      mission.outcome.LandingRule); the reel also holds at target_amplitude_deg
  target_perigee_altitude_m:
    type: double
    unit: "m"
    default_value: 0.0
    read_only: false
    validation: {bounds<>: [-6.4e+6, 1.0e+7]}
    nodes: [controller, release_logic]
    description: >-
      release_rule perigee: the capsule's two-body perigee altitude aimed at (the release at the
      crossing nearest it; above the equatorial radius; the entry interface is 120 km)
  target_latitude_deg:
    type: double
    unit: "deg"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [-90.0, 90.0]}
    nodes: [controller, release_logic]
    description: "release_rule landing: the target's geodetic latitude"
  target_longitude_deg:
    type: double
    unit: "deg"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [-180.0, 180.0]}
    nodes: [controller, release_logic]
    description: "release_rule landing: the target's longitude (east positive)"
  target_reach_m:
    type: double
    unit: "m"
    default_value: 100000.0
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [2.0e+7]}
    nodes: [controller, release_logic]
    description: >-
      release_rule landing: the predicted miss within which the target counts as in reach (and
      the pumping may stop for it)
  perigee_prediction_period_s:
    type: double
    unit: "s"
    default_value: 10.0
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [1.0e+5]}
    nodes: [controller, release_logic]
    description: "release_rule perigee, landing: how often the sampled loop predicts the release"
  state_source:
    type: string
    default_value: "truth"
    read_only: true
    validation: {one_of<>: [[truth, measured, estimate]]}
    nodes: [plant, controller, release_logic, estimator]
    description: >-
      what the controller and the release logic read: truth (the plant's state), measured (raw
      sensor readings: alpha from the exit angle, its rate by differences) or estimate (the Kalman
      filter, core.estimation)
  sensor_seed:
    type: int
    unit: "1"
    default_value: 0
    read_only: true
    validation: {bounds<>: [0, 2147483647]}
    nodes: [plant, estimator]
    description: "seed of the sensors' noise, bias walks and dropouts"
  sensor_reel_length_rate_hz:
    type: double
    unit: "Hz"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 10000.0]}
    nodes: [plant, estimator]
    description: "reel encoder, deployed length: sample rate (0: every control step)"
  sensor_reel_length_noise_m:
    type: double
    unit: "m"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, estimator]
    description: "reel encoder, deployed length: white noise, standard deviation"
  sensor_reel_length_bias_walk_m_per_sqrt_s:
    type: double
    unit: "m/s^0.5"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, estimator]
    description: >-
      reel encoder, deployed length: random-walk bias, standard deviation per square root of a
      second
  sensor_reel_length_quantum_m:
    type: double
    unit: "m"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, estimator]
    description: "reel encoder, deployed length: resolution (0: none)"
  sensor_reel_length_max_m:
    type: double
    unit: "m"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+9]}
    nodes: [plant, estimator]
    description: "reel encoder, deployed length: saturation, largest magnitude (0: none)"
  sensor_reel_length_latency_s:
    type: double
    unit: "s"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 100.0]}
    nodes: [plant, estimator]
    description: "reel encoder, deployed length: delay from the sample to its delivery"
  sensor_reel_length_dropout:
    type: double
    unit: "1"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0]}
    nodes: [plant, estimator]
    description: >-
      reel encoder, deployed length: probability that a sample is lost (1: the channel is off)
  sensor_reel_rate_rate_hz:
    type: double
    unit: "Hz"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 10000.0]}
    nodes: [plant, estimator]
    description: "reel encoder, rate: sample rate (0: every control step)"
  sensor_reel_rate_noise_mps:
    type: double
    unit: "m/s"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, estimator]
    description: "reel encoder, rate: white noise, standard deviation"
  sensor_reel_rate_bias_walk_mps_per_sqrt_s:
    type: double
    unit: "m/s/s^0.5"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, estimator]
    description: >-
      reel encoder, rate: random-walk bias, standard deviation per square root of a second
  sensor_reel_rate_quantum_mps:
    type: double
    unit: "m/s"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, estimator]
    description: "reel encoder, rate: resolution (0: none)"
  sensor_reel_rate_max_mps:
    type: double
    unit: "m/s"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+9]}
    nodes: [plant, estimator]
    description: "reel encoder, rate: saturation, largest magnitude (0: none)"
  sensor_reel_rate_latency_s:
    type: double
    unit: "s"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 100.0]}
    nodes: [plant, estimator]
    description: "reel encoder, rate: delay from the sample to its delivery"
  sensor_reel_rate_dropout:
    type: double
    unit: "1"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0]}
    nodes: [plant, estimator]
    description: "reel encoder, rate: probability that a sample is lost (1: the channel is off)"
  sensor_tension_rate_hz:
    type: double
    unit: "Hz"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 10000.0]}
    nodes: [plant, estimator]
    description: "deployer load cell: sample rate (0: every control step)"
  sensor_tension_noise_n:
    type: double
    unit: "N"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, estimator]
    description: "deployer load cell: white noise, standard deviation"
  sensor_tension_bias_walk_n_per_sqrt_s:
    type: double
    unit: "N/s^0.5"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, estimator]
    description: >-
      deployer load cell: random-walk bias, standard deviation per square root of a second
  sensor_tension_quantum_n:
    type: double
    unit: "N"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, estimator]
    description: "deployer load cell: resolution (0: none)"
  sensor_tension_max_n:
    type: double
    unit: "N"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+9]}
    nodes: [plant, estimator]
    description: "deployer load cell: saturation, largest magnitude (0: none)"
  sensor_tension_latency_s:
    type: double
    unit: "s"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 100.0]}
    nodes: [plant, estimator]
    description: "deployer load cell: delay from the sample to its delivery"
  sensor_tension_dropout:
    type: double
    unit: "1"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0]}
    nodes: [plant, estimator]
    description: "deployer load cell: probability that a sample is lost (1: the channel is off)"
  sensor_exit_angle_rate_hz:
    type: double
    unit: "Hz"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 10000.0]}
    nodes: [plant, estimator]
    description: "tether exit-angle sensor: sample rate (0: every control step)"
  sensor_exit_angle_noise_rad:
    type: double
    unit: "rad"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, controller, release_logic, estimator]
    description: "tether exit-angle sensor: white noise, standard deviation"
  sensor_exit_angle_bias_walk_rad_per_sqrt_s:
    type: double
    unit: "rad/s^0.5"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, estimator]
    description: >-
      tether exit-angle sensor: random-walk bias, standard deviation per square root of a second
  sensor_exit_angle_quantum_rad:
    type: double
    unit: "rad"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, controller, release_logic, estimator]
    description: "tether exit-angle sensor: resolution (0: none)"
  sensor_exit_angle_max_rad:
    type: double
    unit: "rad"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+9]}
    nodes: [plant, estimator]
    description: "tether exit-angle sensor: saturation, largest magnitude (0: none)"
  sensor_exit_angle_latency_s:
    type: double
    unit: "s"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 100.0]}
    nodes: [plant, estimator]
    description: "tether exit-angle sensor: delay from the sample to its delivery"
  sensor_exit_angle_dropout:
    type: double
    unit: "1"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0]}
    nodes: [plant, estimator]
    description: >-
      tether exit-angle sensor: probability that a sample is lost (1: the channel is off)
  sensor_gnss_rate_hz:
    type: double
    unit: "Hz"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 10000.0]}
    nodes: [plant, estimator]
    description: "relative GNSS fix of the capsule (per axis): sample rate (0: every control step)"
  sensor_gnss_noise_m:
    type: double
    unit: "m"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, estimator]
    description: "relative GNSS fix of the capsule (per axis): white noise, standard deviation"
  sensor_gnss_bias_walk_m_per_sqrt_s:
    type: double
    unit: "m/s^0.5"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, estimator]
    description: >-
      relative GNSS fix of the capsule (per axis): random-walk bias, standard deviation per square
      root of a second
  sensor_gnss_quantum_m:
    type: double
    unit: "m"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, estimator]
    description: "relative GNSS fix of the capsule (per axis): resolution (0: none)"
  sensor_gnss_max_m:
    type: double
    unit: "m"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+9]}
    nodes: [plant, estimator]
    description: >-
      relative GNSS fix of the capsule (per axis): saturation, largest magnitude (0: none)
  sensor_gnss_latency_s:
    type: double
    unit: "s"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 100.0]}
    nodes: [plant, estimator]
    description: >-
      relative GNSS fix of the capsule (per axis): delay from the sample to its delivery
  sensor_gnss_dropout:
    type: double
    unit: "1"
    default_value: 1.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0]}
    nodes: [plant, estimator]
    description: >-
      relative GNSS fix of the capsule (per axis): probability that a sample is lost (1: the channel
      is off)
  estimator_accel_noise_rad2_s3:
    type: double
    unit: "rad^2/s^3"
    default_value: 1.0e-14
    read_only: true
    validation: {bounds<>: [0.0, 1.0]}
    nodes: [estimator]
    description: >-
      estimator: process noise density on the libration's angular acceleration (the full model's
      stretch and snaps that the filter's reduced model lacks)
  estimator_gate_nis:
    type: double
    unit: "1"
    default_value: 16.0
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [1.0e+6]}
    nodes: [estimator]
    description: >-
      estimator: refuse a reading whose normalized innovation squared exceeds this (16: chi-square,
      1 degree of freedom, p = 6e-5)
  estimator_divergence_samples:
    type: int
    unit: "1"
    default_value: 20
    read_only: true
    validation: {bounds<>: [1, 1000000]}
    nodes: [estimator]
    description: >-
      estimator: this many angle periods with no reading accepted (or a covariance not positive
      definite) declare the filter diverged; it re-initialises after this many consecutive agreeing
      readings of each angle channel (core.estimation)
  estimator_taut_tension_n:
    type: double
    unit: "N"
    default_value: 0.05
    read_only: true
    validation: {bounds<>: [0.0, 10000.0]}
    nodes: [estimator]
    description: >-
      estimator: exit-angle readings are used only while the measured tension is at least this (a
      slack tether bows away from the capsule)
  estimator_stale_s:
    type: double
    unit: "s"
    default_value: 5.0
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [1.0e+5]}
    nodes: [estimator]
    description: "estimator: readings older than this on arrival are refused as stale"
  # the high-fidelity plant (core.inertial, core.beads)
  gravity:
    type: string
    default_value: "linear"
    read_only: true
    validation: {one_of<>: [[linear, exact, exact_j2]]}
    nodes: [plant, controller, release_logic]
    description: >-
      gravity of the full model: linear (the gravity gradient to first order in l/R), exact
      (inverse-square field, inertial frame) or exact_j2 (plus Earth's J2 at the orbit's
      inclination); beads is always exact
  mother_mass_kg:
    type: double
    unit: "kg"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+9]}
    nodes: [plant]
    description: >-
      mother satellite's mass with exact gravity; 0 = infinitely heavy (its orbit Keplerian, as the
      linearised model takes it)
  tether_segments:
    type: int
    unit: "1"
    default_value: 20
    read_only: true
    validation: {bounds<>: [1, 200]}
    nodes: [plant]
    description: >-
      beads: number of tether segments N at initial_length_m (nodes are inserted or removed at the
      reel as it pays out or reels in)
  tether_linear_density_kg_m:
    type: double
    unit: "kg/m"
    default_value: 0.00019
    read_only: true
    validation: {bounds<>: [0.0, 0.1]}
    nodes: [plant, controller]
    description: "beads: tether mass per unit length (0.5 mm Dyneema: 1.96e-7 m^2 x 970 kg/m^3)"
  beads_wall_budget_s:
    type: double
    unit: "s"
    default_value: 600.0
    read_only: true
    validation: {gt<>: [0.0], lt_eq<>: [1.0e+6]}
    nodes: []
    description: >-
      beads: longest wall time simulate may take: a run estimated longer (its RK4 step follows the
      tether's fastest mode) is refused before it starts
  initial_out_of_plane_deg:
    type: double
    unit: "deg"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [-45.0, 45.0]}
    nodes: [plant]
    description: "beads: initial angle of the tether out of the orbit plane"
  initial_out_of_plane_rate_deg_s:
    type: double
    unit: "deg/s"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [-0.5, 0.5]}
    nodes: [plant]
    description: "beads: initial out-of-plane angular rate of the tether"

  # the reel-rate law (mission.rules' registry: control_law_of) and the taut-tether law's keys
  # (mission.taut)
  control_law:
    type: string
    default_value: "swing"
    read_only: true
    validation: {one_of<>: [[swing, taut_swing]]}
    nodes: [controller]
    description: >-
      reel law of the final phase: swing (the paper's, mission.swing) or taut_swing (the swing law
      with a tension guard, out-of-plane damping and a final reel-in, mission.taut)
  tension_min_n:
    type: double
    unit: "N"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 10000.0]}
    nodes: [controller]
    description: "least tether tension a mission must keep in every segment (taut_swing's floor)"
  taut_tension_margin_n:
    type: double
    unit: "N"
    default_value: 0.05
    read_only: true
    validation: {bounds<>: [0.0, 10000.0]}
    nodes: [controller]
    description: >-
      taut_swing: the reel stops paying out, or reels in, when the predicted or measured tension
      falls to tension_min_n plus this
  taut_out_of_plane_gain_mps:
    type: double
    unit: "m/s"
    default_value: 1.0
    read_only: true
    validation: {bounds<>: [0.0, 1000.0]}
    nodes: [controller]
    description: >-
      taut_swing: reel rate that damps the out-of-plane libration (paid out near its vertical,
      reeled in near its turning points; 0: off)
  taut_final_reel_in_mps:
    type: double
    unit: "m/s"
    default_value: 3.0
    read_only: true
    validation: {bounds<>: [0.0, 1000.0]}
    nodes: [controller]
    description: >-
      taut_swing: after the hold latch, reel in at this rate on the swing toward the vertical until
      the release (clamped to reel_rate_max_mps; 0: hold)
  taut_payout_bias_mps:
    type: double
    unit: "m/s"
    default_value: 0.5
    read_only: true
    validation: {bounds<>: [-1000.0, 1000.0]}
    nodes: [controller]
    description: >-
      taut_swing: constant reel rate added to the swing law while pumping, so that the tether grows
      toward reel_length_max_m

# The nodes' own keys (never MissionConfig's): parameter files, ros2 param, hil --plant/--driver.
node:
  time_mode:
    type: string
    default_value: "lockstep"
    validation: {one_of<>: [[lockstep, realtime]]}
    read_only: true
    nodes: [plant, controller, release_logic, estimator, recorder, reel_driver]
    description: >-
      lockstep (plant waits for the command answering each state; simulated time) or realtime
      (plant, controller on wall timers scaled by speedup)
  speedup:
    type: double
    unit: "1"
    default_value: 1.0
    read_only: false
    validation: {bounds<>: [0.001, 1.0e+6]}
    nodes: [plant, controller, reel_driver]
    description: "real-time factor in time_mode realtime: simulated seconds per wall second"
  command_timeout_periods:
    type: double
    unit: "1"
    default_value: 3.0
    read_only: false
    validation: {bounds<>: [1.0, 1.0e+6]}
    nodes: [plant, reel_driver]
    description: >-
      reel watchdog (plant: hold the reel; reel driver: engage the brake) after this many control
      periods without a valid reel/command (simulated time: plant steps)
  command_timeout_s:
    type: double
    unit: "s"
    default_value: 0.0
    read_only: false
    validation: {bounds<>: [0.0, 3600.0]}
    nodes: [plant, reel_driver]
    description: >-
      realtime: and at least this long without a valid command (wall clock; a margin for timer
      jitter at a high speedup); 0 = the periods alone
  lockstep_resends:
    type: int
    unit: "1"
    default_value: 2
    read_only: false
    validation: {bounds<>: [0, 1000000]}
    nodes: {plant: {}, reel_driver: {read_only: true}}
    description: >-
      lockstep: the plant publishes an unanswered state again this many times, then steps without an
      answer (a missed step); the reel driver steps without a command once the plant has resent the
      state this many times (give both the same value)
  diagnostics_period_s:
    type: double
    unit: "s"
    default_value: 1.0
    read_only: false
    validation: {bounds<>: [0.01, 3600.0]}
    nodes: [plant, controller, release_logic, estimator, reel_driver]
    description: >-
      publish diagnostic_msgs/DiagnosticArray on /diagnostics every this many seconds (wall clock)
  command_stale_periods:
    type: double
    unit: "1"
    default_value: 3.0
    read_only: false
    validation: {bounds<>: [0.0, 1.0e+6]}
    nodes: [plant, reel_driver]
    description: >-
      refuse a reel command that answers a state more than this many control periods old (simulated
      time)
  separation_alpha_tolerance_rad:
    type: double
    unit: "rad"
    default_value: 0.01
    read_only: true
    validation: {bounds<>: [1.0e-6, 0.5]}
    nodes: [plant]
    description: "release only with |alpha| at most this at the releasing state"
  separation_max_age_steps:
    type: int
    unit: "1"
    default_value: 10
    read_only: true
    validation: {bounds<>: [0, 255]}
    nodes: [plant]
    description: >-
      realtime: release only on a Separation computed from a state at most this many steps old
      (lockstep: LOCKSTEP_REACH_STEPS, 1000)
  lockstep_resend_s:
    type: double
    unit: "s"
    default_value: 0.5
    read_only: false
    validation: {bounds<>: [0.001, 3600.0]}
    nodes: [plant]
    description: >-
      lockstep: publish the current state again when no command answered it for this long (wall
      clock)
  lockstep_wait_subscribers:
    type: int
    unit: "1"
    default_value: 1
    read_only: true
    validation: {bounds<>: [0, 1000]}
    nodes: [plant]
    description: "lockstep: publish the first state once tether/state has this many subscribers"
  realtime_wait_for_command:
    type: bool
    default_value: false
    read_only: true
    nodes: [plant]
    description: >-
      realtime: publish the first state again every period, and start the clock only once a valid
      reel command answers it (a bench: no steps, no watchdog periods before the commander is up)
  publish_clock:
    type: bool
    default_value: true
    read_only: true
    nodes: [plant]
    description: "publish /clock with the simulated time"
  aux_every_steps:
    type: int
    unit: "1"
    default_value: 1
    read_only: true
    validation: {bounds<>: [1, 1000000]}
    nodes: [plant]
    description: >-
      publish tether/capsule_position, tether/tension, tether/shape and /clock on every N-th step
      only (and on the first, and once detached); tether/state goes out every step
  reel_source:
    type: string
    default_value: "model"
    validation: {one_of<>: [[model, joint_states]]}
    read_only: true
    nodes: [plant]
    description: >-
      where the reel length and rate come from: model (the plant's reel model follows reel/command)
      or joint_states (the reel's joint on /joint_states: a reel driver or a real reel, docs/hil.md)
  reel_feedback_timeout_s:
    type: double
    unit: "s"
    default_value: 0.5
    read_only: false
    validation: {bounds<>: [0.001, 3600.0]}
    nodes: [plant]
    description: "joint_states: no valid sample for this long is feedback lost (wall clock)"
  reel_feedback_extrapolation_periods:
    type: double
    unit: "1"
    default_value: 1.0
    read_only: false
    validation: {bounds<>: [0.0, 100.0]}
    nodes: [plant]
    description: >-
      joint_states, realtime: extrapolate the newest sample with its rate for at most this many
      control periods, then hold (0 = zero-order hold)
  reel_feedback_position_tolerance_m:
    type: double
    unit: "m"
    default_value: 0.01
    read_only: true
    validation: {bounds<>: [1.0e-9, 100.0]}
    nodes: [plant]
    description: "joint_states: measurement noise allowed on the length (encoder counts, jitter)"
  reel_feedback_start_tolerance_m:
    type: double
    unit: "m"
    default_value: 1.0
    read_only: true
    validation: {bounds<>: [1.0e-9, 1.0e+6]}
    nodes: [plant]
    description: >-
      joint_states: start once a sample's length is this close to the initial reel length
  summary_file:
    type: string
    default_value: ""
    read_only: true
    nodes: [plant, controller, release_logic]
    description: >-
      write a JSON summary to this file (plant: the mission summary and its counters, at exit;
      controller: the deployment's phase records, stage1 into the brake stage and deployed into the
      hand-over, at each phase change; release_logic: an aiming release rule's guidance, at its
      first prediction, the arming and the release); empty = none
  halt_on_release:
    type: bool
    default_value: false
    read_only: true
    nodes: [plant]
    description: "stop stepping after the first state published without the capsule"
  reel_joint_name:
    type: string
    default_value: "reel_joint"
    validation: {not_empty<>: []}
    read_only: true
    nodes: [plant, reel_driver]
    description: "the reel's joint in sensor_msgs/JointState"
  reel_joint_type:
    type: string
    default_value: "revolute"
    validation: {one_of<>: [[revolute, prismatic]]}
    read_only: true
    nodes: [plant, reel_driver]
    description: >-
      revolute (position in rad of the spool, velocity rad/s) or prismatic (m of tether paid out,
      m/s)
  spool_radius_m:
    type: double
    unit: "m"
    default_value: 0.1
    read_only: true
    validation: {bounds<>: [0.0001, 100.0]}
    nodes: [plant, reel_driver]
    description: "reel spool radius: tether length per radian of the spool"
  joint_position_offset_m:
    type: double
    unit: "m"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [-1.0e+7, 1.0e+7]}
    nodes: [plant, reel_driver]
    description: "deployed tether length at joint position 0"
  enabled:
    type: bool
    default_value: true
    read_only: false
    nodes: [controller]
    description: "pump with the swing law; false holds the reel"
  state_timeout_s:
    type: double
    unit: "s"
    default_value: 1.0
    read_only: false
    validation: {bounds<>: [0.001, 3600.0]}
    nodes: [controller]
    description: >-
      realtime: command MODE_HOLD when no valid tether/state arrived for this long (wall clock)
  state_timeout_periods:
    type: double
    unit: "1"
    default_value: 3.0
    read_only: false
    validation: {bounds<>: [1.0, 1.0e+6]}
    nodes: [controller, release_logic]
    description: >-
      realtime: a tether/state whose stamp is older than this many control periods behind /clock
      (simulated time) is stale
  answer_on_state:
    type: bool
    default_value: true
    read_only: true
    nodes: [controller]
    description: >-
      realtime: answer each new valid state at once (lowest latency for hardware in the loop);
      false: command from the newest state on the timer only
  ros2_control_controller_name:
    type: string
    default_value: ""
    read_only: true
    nodes: {controller: {}, recorder: {}, reel_driver: {default_value: reel_velocity_controller}}
    description: >-
      the ros2_control forward_command_controller whose /<name>/commands topic
      (std_msgs/Float64MultiArray) carries the reel rate [m/s]: the controller also publishes there,
      the recorder also records it, the reel driver reads it with command_source ros2_control; empty
      = off
  accept_replayed_states:
    type: bool
    default_value: false
    read_only: true
    nodes: [controller]
    description: >-
      also take states marked as replayed (frame 'orbital/replay', `tether-deployer replay`): to
      exercise a controller or a reel driver against a recorded mission, never in flight
  autostart:
    type: bool
    default_value: true
    read_only: true
    nodes: [controller, release_logic, estimator]
    description: >-
      lifecycle: configure and activate the node by itself at start (false: wait for an operator's
      configure / activate transitions)
  auto_arm:
    type: bool
    default_value: true
    read_only: true
    nodes: [release_logic]
    description: "permit the release from the start (false: an operator must call ~/arm first)"
  release_max_gap_steps:
    type: int
    unit: "1"
    default_value: 3
    read_only: true
    validation: {bounds<>: [1, 1000]}
    nodes: [release_logic]
    description: >-
      a state continues the previous accepted one only if it is at most this many plant steps later
  arm_confirm_samples:
    type: int
    unit: "1"
    default_value: 2
    read_only: true
    validation: {bounds<>: [1, 1000]}
    nodes: [release_logic]
    description: >-
      arm on the amplitude only once it is at the target on this many consecutive accepted states
  evidence_alpha_tolerance_rad:
    type: double
    unit: "rad"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 0.1]}
    nodes: [release_logic]
    description: >-
      measurement noise allowed on alpha on top of the dynamics' bound between two states
  evidence_rate_tolerance_rad_s:
    type: double
    unit: "rad/s"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 0.01]}
    nodes: [release_logic]
    description: "measurement noise allowed on alpha_rate on top of the dynamics' bound"
  release_confirm_steps:
    type: int
    unit: "1"
    default_value: 20
    read_only: true
    validation: {bounds<>: [1, 100000]}
    nodes: [release_logic]
    description: >-
      a separation the plant's states do not confirm within this many steps counts as refused: fire
      again at the next crossing (lockstep: at least LOCKSTEP_REACH_STEPS, 1000)
  bag:
    type: string
    default_value: ""
    read_only: true
    nodes: [recorder]
    description: "bag folder to create (must not exist); empty: tether_bag_<UTC time>"
  storage:
    type: string
    default_value: "mcap"
    validation: {one_of<>: [[mcap, sqlite3]]}
    read_only: true
    nodes: [recorder]
    description: "rosbag2 storage"
  flush_interval_s:
    type: double
    unit: "s"
    default_value: 0.5
    read_only: true
    validation: {bounds<>: [0.01, 60.0]}
    nodes: [recorder]
    description: >-
      make the bag durable this often (wall clock): at most this much is lost if the recorder is
      killed
  writer_process:
    type: bool
    default_value: false
    read_only: true
    nodes: [recorder]
    description: >-
      write the bag in a child process (the recording process only queues the bytes; for fast
      lockstep missions)
  topics:
    type: string
    default_value: ""
    read_only: true
    nodes: [recorder]
    description: >-
      record only these topics of the suite (comma-separated names; /tether_deployer/config always);
      empty = all
  exclude:
    type: string
    default_value: ""
    read_only: true
    nodes: [recorder]
    description: "do not record these topics of the suite (comma-separated names)"
  command_source:
    type: string
    default_value: "reel_command"
    validation: {one_of<>: [[reel_command, ros2_control]]}
    read_only: true
    nodes: [reel_driver]
    description: >-
      reel_command (ReelCommand on reel/command) or ros2_control (Float64MultiArray on
      /<ros2_control_controller_name>/commands)
  publish_rate_hz:
    type: double
    unit: "Hz"
    default_value: 100.0
    read_only: true
    validation: {bounds<>: [0.1, 10000.0]}
    nodes: [reel_driver]
    description: >-
      realtime: /joint_states samples per wall second (lockstep: the rate of repeating the newest
      sample while waiting)
  publish_on_command:
    type: bool
    default_value: true
    read_only: true
    nodes: [reel_driver]
    description: >-
      realtime: publish a sample as soon as a command acts (with latency_s 0), besides the
      publish_rate_hz timer: the answer does not wait up to one publish period
  time_constant_s:
    type: double
    unit: "s"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 100.0]}
    nodes: [reel_driver]
    description: "velocity loop time constant (first-order lag)"
  latency_s:
    type: double
    unit: "s"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 100.0]}
    nodes: [reel_driver]
    description: "command latency: from arrival to the drive's setpoint (simulated time)"
  deadband_mps:
    type: double
    unit: "m/s"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 10.0]}
    nodes: [reel_driver]
    description: "commanded rates below this are zero"
  counts_per_rev:
    type: int
    unit: "1"
    default_value: 0
    read_only: true
    validation: {bounds<>: [0, 1073741824]}
    nodes: [reel_driver]
    description: "encoder counts per spool revolution; 0 = ideal"
  motor_torque_max_n_m:
    type: double
    unit: "N m"
    default_value: 0.0
    read_only: true
    validation: {bounds<>: [0.0, 1.0e+9]}
    nodes: [reel_driver]
    description: "motor torque limit at the spool; 0 = none"
  spool_inertia_kg_m2:
    type: double
    unit: "kg m^2"
    default_value: 1.0
    read_only: true
    validation: {bounds<>: [1.0e-6, 1.0e+9]}
    nodes: [reel_driver]
    description: "spool and motor inertia at the spool (with the torque limit)"
  model_step_s:
    type: double
    unit: "s"
    default_value: 0.001
    read_only: true
    validation: {bounds<>: [1.0e-6, 1.0]}
    nodes: [reel_driver]
    description: "integration step of the velocity loop (simulated)"
  sync_from_state:
    type: bool
    default_value: true
    read_only: true
    nodes: [reel_driver]
    description: >-
      take the reel length, rate and time from the first tether/state if the driver is behind it (a
      restart)
