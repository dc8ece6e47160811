# Chassis motion of the full vehicle (quarter_car_sim vehicle_plant_node), one sample every
# 1 ms of simulation time, published with the four corners' PlantMeasurement of the same
# sample (same sequence and stamp). SI units; relative to static equilibrium under gravity;
# axes and signs of ISO 8855: x forward, y to the left, z up; pitch > 0 nose down, roll > 0
# left side up. Heave, pitch and roll are the chassis' motion at and about its centre of gravity.

# stamp = simulation time of the sample; frame_id = plant backend ("mujoco_full_vehicle")
std_msgs/Header header
# Sample index k: the sample at simulation time k * sample_time (0 at t = 0).
uint64 sequence

# Position [m, rad], rate [m/s, rad/s] and acceleration (gravity removed) [m/s^2, rad/s^2].
float64 heave_m
float64 pitch_rad
float64 roll_rad
float64 heave_rate_m_s
float64 pitch_rate_rad_s
float64 roll_rate_rad_s
float64 heave_accel_m_s2
float64 pitch_accel_rad_s2
float64 roll_accel_rad_s2

# Vertical acceleration at the seat (gravity removed) [m/s^2], and where the seat is: behind the
# front axle and left of the car's centre plane [m] (the vehicle file's seat position).
float64 seat_accel_m_s2
float64 seat_from_front_axle_m
float64 seat_left_of_centre_m
