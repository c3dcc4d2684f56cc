# The YES2 reference of the paper: a free libration of 40 deg on a 30 km tether at R0 = 6645 km
# (Williams et al. 2009, as quoted by Aslanov), released at the first crossing of the vertical.
# No swing law (lambda = 0); the release is armed from the start (target = initial amplitude).
/**:
  ros__parameters:
    model: full
    lambda_m: 0.0
    initial_amplitude_deg: 40.0
    initial_length_m: 30000.0
    target_amplitude_deg: 40.0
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
    time_limit_orbits: 10.0
