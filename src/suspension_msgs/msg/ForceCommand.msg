# Actuator force command from the controller to the plant.

# stamp = simulation time of the measurement this command answers
std_msgs/Header header
# Sequence number of the PlantMeasurement this command answers.
uint64 measurement_sequence
# Force between chassis and wheel [N], positive pushes the chassis up and the
# wheel down. For the H-infinity strategies: u = u_hinf - c0 * deflection_rate.
float64 force_n
# Semi-active damper command (NaN when not used): the damping coefficient [N s/m], or the
# valve current [A], as the plant's damper map says (its `command`). A semi-active plant
# given neither sets its damper to give force_n as nearly as it can (the projection on its
# map); for a semi-active strategy force_n is the force it expects the damper to give.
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
