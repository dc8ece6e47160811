# One sample of the quarter-car plant, published every 1 ms of simulation time.
# SI units; heights are positive upward and measured from the static equilibrium
# under gravity (0 at rest on a flat road at z_r = 0).

# stamp = simulation time of the sample; frame_id = plant backend ("mujoco", "two_dof")
std_msgs/Header header
# Sample index k: the sample at simulation time k * sample_time (0 at t = 0).
uint64 sequence

# --- Sensors: what the controller may use -------------------------------------
# Suspension deflection z_def = z_s - z_us relative to static equilibrium [m]
# (negative = compression).
float64 deflection_m
# Deflection rate dz_def/dt [m/s].
float64 deflection_rate_m_s
# Chassis (sprung mass) vertical acceleration z_s'' [m/s^2] (gravity removed).
float64 sprung_accel_m_s2

# --- Simulator ground truth: for recording and analysis only -----------------
# Chassis (sprung mass) height z_s relative to static equilibrium [m].
float64 sprung_height_m
# Wheel (unsprung mass) centre height z_us relative to static equilibrium [m].
float64 unsprung_height_m
# Road height under the tire z_r [m].
float64 road_height_m
# Tire normal force on the road [N] (>= 0; static value (m_s + m_us) g).
float64 tire_force_n
# True while the tire touches the road.
bool wheel_in_contact
# Actuator force actually applied this step, after the force bound and lag [N]
# (positive pushes the chassis up and the wheel down).
float64 applied_force_n
# Power the actuator draws [W]: an active actuator's electrical or hydraulic input (< 0 when
# it regenerates), a semi-active damper's valve (i^2 R); 0 with the ideal actuator.
float64 actuator_power_w
# Semi-active damper: its setting over the step, 0 (softest) to 1 (hardest); NaN otherwise.
float64 damper_level
# Suspension travel from the static position to each end stop [m]
# (travel_min_m < 0 < travel_max_m), so the deflection can be judged against them.
float64 travel_min_m
float64 travel_max_m

# --- Plant status --------------------------------------------------------------
# Bit flags, FLAG_* below.
uint32 flags
uint32 FLAG_FAILSAFE_ACTIVE = 1        # no fresh command: passive fail-safe force applied
uint32 FLAG_COMMAND_REJECTED = 2       # the last command was NaN/inf and was rejected
uint32 FLAG_FORCE_SATURATED = 4        # the command exceeded the force bound (semi-active: or lay outside the damper map)
uint32 FLAG_END_STOP = 8               # the suspension is on an end stop
uint32 FLAG_LOCKSTEP_TIMEOUT = 16      # lockstep: the answer to the previous step timed out
