# Controller diagnostics, published at a lower rate than the loop (10 Hz default).

# stamp = time of publication (simulation time when use_sim_time)
std_msgs/Header header
# Strategy in use: "passive", "skyhook", "lti", "lpv".
string strategy
# Vertex-controller file in use (empty for passive and skyhook).
string controller_file
# Loop mode: "realtime" or "lockstep".
string mode

# Latest scheduling parameter and vertex weights.
float64 rho
float64[] vertex_weights
# Latest force command [N].
float64 force_n

# Loop timing over the last status window [s]: period between updates and the
# compute time of one update (schedule, blend, state update, message).
float64 period_mean_s
float64 period_p99_s
float64 period_max_s
float64 compute_mean_s
float64 compute_p99_s
float64 compute_max_s

# Counters since start.
uint64 updates
uint64 missed_periods
uint64 stale_inputs
uint64 invalid_inputs
uint64 saturated_updates
uint64 failsafe_updates

# Faults seen since the previous status (so that a fault shorter than the status
# period is not missed): bit flags, FAULT_* below.
uint32 fault_flags
uint32 FAULT_INVALID_MEASUREMENT = 1   # NaN, infinite or out-of-range measurement
uint32 FAULT_STALE_MEASUREMENT = 2     # no measurement within the timeout
uint32 FAULT_STATE_DIVERGED = 4        # controller state not finite or beyond its bound
uint32 FAULT_FORCE_SATURATED = 8       # force command clipped to the bound
# True while the fail-safe passive damping force is applied (at publication).
bool failsafe_active
# Human-readable description of the active faults (empty when none).
string fault_text
