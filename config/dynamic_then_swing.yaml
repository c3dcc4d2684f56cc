# A YES2-like dynamic deployment (core/deployment.py), handed over to the swing law, then the
# paper's final phase to 74.5 deg and the release at the vertical.
#   stage 1: the static law from 500 m on the local vertical to 3.4 km (YES2 held its first
#            stage 3.4 km below Foton), the tether near the vertical;
#   stage 2: the motor idle, the tether slips off against a friction brake (ReelCommand
#            MODE_BRAKE) whose force tracks a speed reference (up at 0.005 m/s^2 to 8 m/s, down
#            to rest at 25 km); the fast payout swings the tether ahead of the vertical;
#   hand-over: 50 m before 25 km the motor takes over, the command blended from the brake's
#            stopping profile into the swing law (lambda 750 m) within 600 s.
# Runs with `tether-deployer simulate --config ...` and through the nodes with
# `tether-deployer mission --config ... [--bag DIR]`. Full model only (the brake acts through
# the tether's tension; it needs the strain-rate damping).
/**:
  ros__parameters:
    model: full
    deployment: dynamic
    deploy_start_length_m: 500.0
    deploy_rate_gain: 0.3
    deploy_approach_gain: 0.5
    deploy_stage1_length_m: 3400.0
    deploy_speed_max_mps: 8.0
    deploy_accel_mps2: 0.005
    deploy_brake_gain_per_s: 0.05
    brake_force_min_n: 0.01
    brake_force_max_n: 5.0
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
