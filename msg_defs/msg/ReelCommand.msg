# Command to the tether reel. SI units: m, m/s, N.

# stamp: time the command was issued (simulation or wall time). frame_id unused.
std_msgs/Header header

# Reel follows reel_rate_mps.
uint8 MODE_RATE=0
# Hold: zero reel rate, brake applied; reel_rate_mps is ignored.
uint8 MODE_HOLD=1
# Brake: motor idle, the tether slips off the spool against a friction brake of force
# brake_force_n (passive deployment, as on YES2); reel_rate_mps is ignored.
uint8 MODE_BRAKE=2

# One of MODE_RATE, MODE_HOLD, MODE_BRAKE.
uint8 mode

# Commanded reel rate dl0/dt [m/s]; positive pays tether out, negative reels it in.
float64 reel_rate_mps

# Friction force of the brake [N], >= 0, in MODE_BRAKE; 0 otherwise.
float64 brake_force_n

# Sequence number [1], strictly increasing per publisher, so a driver can reject stale or
# repeated commands.
uint64 sequence

# The TetherState.step this command answers [1]; 0 when not running in lockstep.
uint64 state_step
