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

# Counters since start (they saturate at 2^64 - 1). missed_periods: real time, periods of
# the loop without an update; lockstep, the samples missing from the measurements received
# (= sequence_gaps: duplicates and backward jumps are not counted).
uint64 updates
uint64 missed_periods
uint64 stale_inputs
uint64 invalid_inputs
uint64 saturated_updates
uint64 failsafe_updates
# Measurement sequence numbers and stamps (docs/controller.md "Faults and fail-safe"),
# counters since start: samples missing between the measurements received, duplicates
# (ignored), jumps backward and forward by more than stale_timeout_s of sample times
# (counted at arrival; fail-safe), wrap-arounds (2^64 - 1 -> 0), stamps that are negative
# or not sequence x sample_time, and updates put in fail-safe because the input was
# interrupted (a jump, or the plant reporting that it applied its own fail-safe force).
uint64 sequence_gaps
uint64 duplicate_measurements
uint64 backward_jumps
uint64 forward_jumps
uint64 sequence_wraps
uint64 implausible_stamps
uint64 interrupted_inputs

# Faults seen since the previous status (so that a fault shorter than the status
# period is not missed): bit flags, FAULT_* below.
uint32 fault_flags
uint32 FAULT_INVALID_MEASUREMENT = 1   # NaN, infinite or out-of-range measurement
uint32 FAULT_STALE_MEASUREMENT = 2     # no measurement within the timeout
uint32 FAULT_STATE_DIVERGED = 4        # controller state not finite or beyond its bound
uint32 FAULT_FORCE_SATURATED = 8       # force command clipped to the bound
uint32 FAULT_SEQUENCE = 16             # measurement sequence gap, duplicate, jump or wrap-around
uint32 FAULT_INPUT_INTERRUPTED = 32    # sequence jump beyond stale_timeout_s, or plant fail-safe: fail-safe
uint32 FAULT_IMPLAUSIBLE_STAMP = 64    # stamp negative or not sequence x sample_time
# True while the fail-safe passive damping force is applied (at publication; also from the
# start until the first recovery_samples good measurements).
bool failsafe_active
# Human-readable description of the active faults (empty when none).
string fault_text
