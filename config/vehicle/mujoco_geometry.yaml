# Geometry and parameters of the MuJoCo multi-body quarter car (double wishbone).
# Loaded by quarter_car_sim.models.corner_geometry; the MuJoCo backend (make_backend("mujoco", ...)) builds from it.
# The masses, the spring/damper rates at the wheel and the tire stiffness come from the
# vehicle file (config/vehicle/*.yaml); this file holds what the 2-DOF model has not.
#
# Points are (y, z) in metres in the chassis frame at the design (static) position:
# y lateral, outward from the car's centre plane; z up, 0 at the wheel-centre height.
# Every hinge axis is longitudinal (x), so the linkage moves in the y-z plane.
mujoco_quarter_car:
  linkage:
    lower_arm_inner_m: [0.30, -0.12]    # lower wishbone pivot on the body
    lower_arm_outer_m: [0.68, -0.15]    # lower ball joint on the upright
    upper_arm_inner_m: [0.42, 0.17]     # upper wishbone pivot on the body (short upper arm:
    upper_arm_outer_m: [0.64, 0.17]     #   camber gain in bump); upper ball joint
    wheel_centre_m: [0.75, 0.0]         # wheel centre, fixed to the upright
    strut_top_m: [0.53, 0.52]           # strut (spring, damper, actuator) top mount on the body
    strut_bottom_m: [0.56, -0.14]       # strut lower mount on the lower arm
  # Split of the vehicle's unsprung mass (m_us) over the unsprung parts; must sum to 1.
  unsprung_mass_fractions:
    wheel: 0.56          # rim, tire, hub, brake disc
    upright: 0.28        # knuckle, caliper, bearing
    lower_arm: 0.11
    upper_arm: 0.05
  tire:
    radius_m: 0.30               # unloaded radius (a sphere for the contact: one point, any camber)
    radial_damping_n_s_m: 50.0   # small tire damping (the 2-DOF model has none)
    # Lateral force of the rolling tire, F_y = -(C_alpha / V) v_slip, as MuJoCo's viscous
    # friction, saturated at mu F_z (cornering stiffness 60 kN/rad at V = 20 m/s).
    lateral_damping_n_s_m: 3000.0
    friction_coefficient: 1.0
    contact_impedance: 0.01      # soft-constraint d: small, or it adds apparent mass
  simulation:
    timestep_s: 0.001            # MuJoCo step; the sample (1 ms) is split into steps of this size
    loop_closure_time_constant_s: 0.002   # upper ball joint (equality), >= 2 timesteps
    end_stop_time_constant_s: 0.002       # joint limits at the travel bounds, >= 2 timesteps
