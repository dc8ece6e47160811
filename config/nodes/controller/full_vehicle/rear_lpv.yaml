# A rear corner's controller of the full vehicle: the LPV controller designed on the rear corner
# (config/design/full_vehicle/rear_lpv.yaml), scheduled as the quarter car's
# (config/nodes/controller/lpv.yaml says how).
# The quarter car's config/nodes/controller/lpv.yaml on the rear corner vehicle, in lockstep.
# Keyed /** so it applies in any namespace; the topics keep their relative defaults, so under
# /rear_left or /rear_right they are that corner's (docs/full-vehicle.md, "Corner controllers"):
#   ros2 run suspension_control controller_node --ros-args -r __ns:=/rear_left \
#     --params-file config/nodes/controller/full_vehicle/rear_lpv.yaml
/**:
  ros__parameters:
    strategy: lpv
    controller_file: config/controllers/full_vehicle/rear_lpv.yaml
    rho_min: 0.0
    rho_max: 1.0
    schedule_comfort_fraction: 0.65
    schedule_limit_fraction: 0.75
    schedule_lead_time_s: 0.03           # the schedule reads z_def + 0.03 s * z_def' [s]
    rho_attack_time_constant_s: 0.0      # toward deflection control at once
    rho_release_time_constant_s: 0.2     # back to comfort smoothly
    rho_rate_limit_per_s: 0.0            # no rate limit (the design is verified for any rate)
    anti_windup: auto               # conditioned (Hanus) when the file allows it, else none
    divergence_force_factor: 10.0   # |C x| (state part of u_hinf) > 10 * force_limit_n: diverged
    vehicle_file: config/vehicle/renault_scenic_full_rear.yaml
    mode: lockstep                  # one update per measurement: the vehicle plant waits for the four corners
    sample_time_s: 0.001
    status_rate_hz: 10.0
    force_limit_n: 3000.0           # command bound +- [N]
    failsafe_damping_n_s_m: 1500.0  # fail-safe passive damper [N s/m] (the reference c)
    stale_timeout_s: 0.02           # real-time mode: no measurement for 20 ms = stale
    deflection_margin_m: 0.02       # out of range beyond the travel bounds by more than this
    max_deflection_rate_m_s: 5.0
    max_sprung_accel_m_s2: 200.0
    recovery_samples: 20            # good samples before the strategy takes over again
    transfer_time_s: 0.1            # bumpless transfer: adds <= 2 * 3000 N * 1 ms / 0.1 s = 60 N per sample
