# A front corner's controller of the full vehicle: the passive reference (the actuator reproduces the
# reference damper).
# The quarter car's config/nodes/controller/passive.yaml on the front corner vehicle, in lockstep.
# Keyed /** so it applies in any namespace; the topics keep their relative defaults, so under
# /front_left or /front_right they are that corner's (docs/full-vehicle.md, "Corner controllers"):
#   ros2 run suspension_control controller_node --ros-args -r __ns:=/front_left \
#     --params-file config/nodes/controller/full_vehicle/front_passive.yaml
/**:
  ros__parameters:
    strategy: passive
    passive_damper: linear          # linear (c below) or table (damper curve of damper_table_file)
    passive_damping_n_s_m: 1500.0
    damper_table_file: config/vehicle/suspension_tables.yaml
    vehicle_file: config/vehicle/renault_scenic_full_front.yaml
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
