# Capsule separation (tether release) event. SI units: rad, rad/s, m, m/s.

# stamp: release time (simulation or wall time).
# frame_id: "orbital" -- the orbital frame at the release instant (x radial outward,
# y along-track, z orbit normal).
std_msgs/Header header

# True anomaly of the mother satellite at release [rad].
float64 true_anomaly_rad
# Libration angle at release [rad]; positive when the capsule trails the mother satellite.
float64 alpha_rad
# Libration rate at release [rad/s].
float64 alpha_rate_rad_s
# Stretched tether length at release [m].
float64 length_m
# Libration amplitude at release [rad].
float64 amplitude_rad

# Change of the capsule's perigee by the paper's formula [m]; negative lowers the perigee.
float64 delta_h_m
# Capsule perigee radius from Earth's centre, two-body propagation of the release state [m].
float64 perigee_radius_m
# Capsule perigee altitude above Earth's equatorial radius 6378137 m, two-body [m].
float64 perigee_altitude_m

# Capsule inertial position at release [m], components in the orbital frame at that instant,
# origin at Earth's centre.
geometry_msgs/Point capsule_position_m
# Capsule inertial velocity at release [m/s], components in the orbital frame at that instant.
geometry_msgs/Vector3 capsule_velocity_mps
