# The default mission (config/aslanov2015.yaml) aimed at a named point on its ground track:
# release_rule landing (mission/outcome.py: LandingRule) predicts the landing of a release at
# each coming vertical crossing (the coast and the descent) and stops pumping at the amplitude
# whose landing reaches the target's downrange, then arms at the crossing nearest the target.
# The target: the default mission's landing point (simulate --config config/aslanov2015.yaml:
# 19.39 N, -58.54 E, 10,493 km downrange, in the Atlantic east of the Lesser Antilles) moved
# 100 km back along the track, so the rule must steer (the amplitude rule lands 100 km long).
# The point: 18.587 N, -58.965 E, the default landing less 100 km downrange at the same
# crossrange (reports.study_landing.track_point; docs/studies/landing.md). The cap on the amplitude
# is raised to 80 deg (the hold at target_amplitude_deg stays the swing's safety limit).
/**:
  ros__parameters:
    model: full
    lambda_m: 750.0
    initial_amplitude_deg: 40.0
    initial_length_m: 25000.0
    target_amplitude_deg: 80.0     # the cap: the reel holds here at the latest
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
    release_rule: landing
    target_latitude_deg: 18.587    # 100 km short of the default landing along its track
    target_longitude_deg: -58.965
    target_reach_m: 100000.0       # in reach: a predicted miss within 100 km
    perigee_prediction_period_s: 10.0
