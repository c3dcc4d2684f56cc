# The controlled case of Aslanov (IAC-15-C1.7.9), Section IV: the swing law with lambda = 750 m,
# from a libration of 40 deg, a tether of about 25 km, the orbit radius of the YES2 case.
# A ROS 2 parameter file: `ros2 run tether_deployer plant --ros-args --params-file THIS` reads it,
# and so does `tether-deployer simulate --config THIS`. SI units unless the key says otherwise.
/**:
  ros__parameters:
    model: full                    # reduced (inextensible, eq. [5]) or full (viscoelastic)
    lambda_m: 750.0                # swing-law gain [m]: reel rate = -lambda * alpha_dot
    initial_amplitude_deg: 40.0    # start at alpha = +40 deg, alpha_dot = 0
    initial_length_m: 25000.0      # unstretched tether length at the start [m]
    target_amplitude_deg: 74.5     # hold the reel and arm the release from here (paper: 74.5)
    release_after_librations: 0    # 0: arm on the amplitude only
    capsule_mass_kg: 6.0           # YES2's Fotino capsule, about 6 kg
    orbit_radius_m: 6645000.0      # mother's semi-major axis [m] (paper, from the YES2 case)
    eccentricity: 0.0
    initial_true_anomaly_deg: 0.0
    tether_stiffness_n: 19635.0    # EA [N]: 0.5 mm Dyneema, E = 100 GPa on the full section
    tether_damping_n_s: 10000.0    # strain-rate coefficient [N s]: damping ratio ~0.1 at 25 km
    reel_rate_max_mps: 3.0         # reel speed limit [m/s] (the law needs about 1.5 m/s)
    reel_accel_max_mps2: 0.05      # reel acceleration / brake limit [m/s^2]
    reel_length_min_m: 100.0
    reel_length_max_m: 60000.0
    control_rate_hz: 10.0          # controller rate of the nodes [Hz]
    time_limit_orbits: 10.0        # give up after this many orbits without release
