# Actuator force command from the controller to the plant.

# stamp = simulation time of the measurement this command answers
std_msgs/Header header
# Sequence number of the PlantMeasurement this command answers.
uint64 measurement_sequence
# Force between chassis and wheel [N], positive pushes the chassis up and the
# wheel down. For the H-infinity strategies: u = u_hinf - c0 * deflection_rate.
float64 force_n
# Semi-active damper command, DAMPER_COMMAND_* below. NONE (the default of a message that does
# not set it): a semi-active plant sets its damper to give force_n as nearly as it can (the
# projection on its map). DAMPING or CURRENT: the plant sets its damper by damping_n_s_m or
# damper_current_a, as its damper map's `command` says; force_n is then the force the
# controller expects the damper to give.
uint8 damper_command
uint8 DAMPER_COMMAND_NONE = 0
uint8 DAMPER_COMMAND_DAMPING = 1
uint8 DAMPER_COMMAND_CURRENT = 2
# The commanded damping coefficient [N s/m] (DAMPING) and valve current [A] (CURRENT); NaN
# when not commanded.
float64 damping_n_s_m
float64 damper_current_a
# Scheduling parameter rho (rho1 of the design; rho2 = 1 - rho1) used for this
# update; NaN for strategies without scheduling.
float64 rho
# Polytope vertex weights alpha_i used for this update (sum 1; empty when the
# strategy has no vertices).
float64[] vertex_weights
# True when this force is the fail-safe passive damping law, not the strategy.
bool failsafe
