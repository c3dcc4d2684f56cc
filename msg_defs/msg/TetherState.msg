# State of the tethered system (mother satellite, reel, tether, capsule), one plant sample.
# Angles in rad, lengths in m, times in s, forces in N (SI throughout).

# stamp: simulation time (or wall time) of the sample.
# frame_id: "orbital" -- the mother satellite's orbital frame: x radial outward (away from
# Earth's centre), y along-track (direction of motion), z along the orbit normal.
std_msgs/Header header

# Plant step index [1], increases by one per plant step; used by the lockstep
# protocol (a ReelCommand answers one step via ReelCommand.state_step).
uint64 step

# Libration angle of the tether from the local vertical [rad]; positive when the capsule trails
# the mother satellite (lags behind it along-track).
float64 alpha_rad
# Rate of change of alpha [rad/s].
float64 alpha_rate_rad_s

# Stretched tether length, mother satellite to capsule [m].
float64 length_m
# Rate of change of length_m [m/s].
float64 length_rate_mps

# Unstretched deployed tether length l0, as paid out by the reel [m].
float64 reel_length_m
# Reel rate dl0/dt actually applied by the reel [m/s]; positive pays tether out.
float64 reel_rate_mps

# Tether tension [N]; 0 when the tether is slack.
float64 tension_n

# True anomaly of the mother satellite's orbit [rad].
float64 true_anomaly_rad
# Rate of change of the true anomaly [rad/s].
float64 true_anomaly_rate_rad_s
# Distance of the mother satellite from Earth's centre [m].
float64 orbit_radius_m

# Libration amplitude estimated from the energy integral [rad].
float64 amplitude_estimate_rad

# Out-of-plane angle of the tether (mother to capsule) from the orbit plane [rad]; positive
# toward the orbit normal (+z). Zero on the planar models (every model but beads).
float64 out_of_plane_rad
# Rate of change of out_of_plane_rad [rad/s].
float64 out_of_plane_rate_rad_s

# True while the capsule is still attached to the tether; false after separation.
bool capsule_attached
