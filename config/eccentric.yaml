# The mission on an eccentric orbit (e = 0.02) with the release rule that holds there.
# Same tether, capsule and swing law as config/aslanov2015.yaml; the mother's orbit has
# a = 6645 km, e = 0.02 (perigee 134 km, apogee 400 km up). The energy-based amplitude rule
# ignores the orbit's forcing and where on the orbit the release falls: on this orbit it
# released at 50.7 deg with the capsule already below the 120 km entry interface
# (docs/studies/studies.md, study 3). release_rule perigee holds the reel once a crossing
# within two orbits (reel held) is predicted to bring the capsule's two-body perigee to
# target_perigee_altitude_m or lower, and releases at the crossing whose predicted perigee is
# nearest it (mission/outcome.py; here the third: -27.9 km predicted, -30 km flown, where the
# first crossing past the target gave -130.5 km); the reel still holds at target_amplitude_deg
# (a cap that keeps the swing off the top).
/**:
  ros__parameters:
    model: full
    lambda_m: 750.0
    initial_amplitude_deg: 40.0
    initial_length_m: 25000.0
    target_amplitude_deg: 80.0           # the reel's hold: the cap, not the release rule
    release_after_librations: 0
    capsule_mass_kg: 6.0
    orbit_radius_m: 6645000.0
    eccentricity: 0.02
    initial_true_anomaly_deg: 0.0
    tether_stiffness_n: 19635.0
    tether_damping_n_s: 10000.0
    reel_rate_max_mps: 3.0
    reel_accel_max_mps2: 0.05
    reel_length_min_m: 100.0
    reel_length_max_m: 60000.0
    control_rate_hz: 10.0
    time_limit_orbits: 10.0
    release_rule: perigee
    target_perigee_altitude_m: -72000.0  # the circular mission's two-body perigee (-72.05 km)
    perigee_prediction_period_s: 10.0    # the sampled loops' prediction cadence
