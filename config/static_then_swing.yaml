# A static deployment from 500 m on the local vertical to 25 km (core/deployment.py: the
# exponential law dl0/dt = 0.3 omega l0, then an exponential approach), handed over to the swing
# law (lambda 750 m) within 600 s, then the paper's final phase to 74.5 deg and the release.
# Runs with `tether-deployer simulate --config ...` and through the nodes with
# `tether-deployer mission --config ... [--bag DIR]`.
/**:
  ros__parameters:
    model: full
    deployment: static
    deploy_start_length_m: 500.0
    deploy_rate_gain: 0.3          # exponential stage: alpha_e = -0.5 asin(0.4) = -11.8 deg
    deploy_approach_gain: 0.5
    handover_length_m: 50.0
    handover_s: 600.0
    lambda_m: 750.0
    initial_amplitude_deg: 40.0    # not used with a deployment (it starts on the vertical)
    initial_length_m: 25000.0      # the deployment's final length
    target_amplitude_deg: 74.5
    release_after_librations: 0
    capsule_mass_kg: 6.0
    orbit_radius_m: 6645000.0
    eccentricity: 0.0
    initial_true_anomaly_deg: 0.0
    tether_stiffness_n: 19635.0
    tether_damping_n_s: 10000.0
    reel_rate_max_mps: 3.0
    reel_accel_max_mps2: 0.05
    reel_length_min_m: 100.0
    reel_length_max_m: 60000.0
    control_rate_hz: 10.0
    time_limit_orbits: 40.0
