# The default mission on the lumped-mass tether (issue 26): 20 beads of 0.5 mm Dyneema at
# 1.9e-4 kg/m, exact gravity, a 5 deg out-of-plane start, the reel capped at 30 km, and a floor
# of 0.1 N on the tension, flown by the taut-tether law (mission/taut.py, docs/derivation.md
# "The taut-tether law"). `simulate` flies the law as a zero-order hold at the control period
# (its --json summary's "segments": every segment's least tension, the slack episodes, the
# out-of-plane amplitude at release); so do `mission`, `hil` and the sampled loop.
/**:
  ros__parameters:
    model: beads
    tether_segments: 20
    tether_linear_density_kg_m: 1.9e-4
    gravity: exact
    initial_out_of_plane_deg: 5.0
    lambda_m: 750.0
    initial_amplitude_deg: 40.0
    initial_length_m: 25000.0
    target_amplitude_deg: 62.0     # the hold latch; the final reel-in adds about 8 deg
    capsule_mass_kg: 6.0
    orbit_radius_m: 6645000.0
    reel_rate_max_mps: 3.0
    reel_accel_max_mps2: 0.05
    reel_length_min_m: 100.0
    reel_length_max_m: 30000.0     # YES2's class
    control_rate_hz: 10.0
    time_limit_orbits: 10.0
    control_law: taut_swing
    tension_min_n: 0.1             # every segment, at every instant
    taut_tension_margin_n: 0.05    # the guard acts from 0.15 N
    taut_out_of_plane_gain_mps: 1.0
    taut_payout_bias_mps: 0.5      # toward the 30 km cap while pumping
    taut_final_reel_in_mps: 3.0    # the last swing toward the vertical, as the optimum does
