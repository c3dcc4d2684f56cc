# Command to the tether reel. SI units: m, m/s.

# stamp: time the command was issued (simulation or wall time). frame_id unused.
std_msgs/Header header

# Reel follows reel_rate_mps.
uint8 MODE_RATE=0
# Hold: zero reel rate, brake applied; reel_rate_mps is ignored.
uint8 MODE_HOLD=1

# One of MODE_RATE, MODE_HOLD.
uint8 mode

# Commanded reel rate dl0/dt [m/s]; positive pays tether out, negative reels it in.
float64 reel_rate_mps

# Sequence number [1], strictly increasing per publisher, so a driver can reject stale or
# repeated commands.
uint64 sequence

# The TetherState.step this command answers [1]; 0 when not running in lockstep.
uint64 state_step
