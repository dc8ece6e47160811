# Semi-active, two-state Skyhook: c_max when z_s' z_def' > 0, else c_min; z_s' from the measured
# chassis acceleration by a leaky integrator (docs/controller.md "Semi-active strategies").
controller_node:
  ros__parameters:
    strategy: semi_skyhook_two_state
    velocity_estimator_time_constant_s: 1.0   # high-pass corner 0.16 Hz
    damper_file: config/vehicle/semi_active_damper.yaml   # the damper it sets: the plant's (actuator_semi_active.yaml)
    vehicle_file: config/vehicle/renault_scenic.yaml
    mode: realtime                  # realtime (own 1 kHz loop) or lockstep (one update per measurement)
    sample_time_s: 0.001
    measurement_topic: /suspension/measurement
    command_topic: /suspension/force_command
    status_topic: /suspension/controller_status
    status_rate_hz: 10.0
    force_limit_n: 10000.0          # a guard only: the damper's map bounds the force (4000 N s/m at 2.5 m/s)
    failsafe_damping_n_s_m: 1500.0  # fail-safe: the damper set to the passive c (the plant's own fail-safe level)
    stale_timeout_s: 0.02           # real-time mode: no measurement for 20 ms = stale
    deflection_margin_m: 0.02       # out of range beyond the travel bounds by more than this
    max_deflection_rate_m_s: 5.0
    max_sprung_accel_m_s2: 200.0
    recovery_samples: 20            # good samples before the strategy takes over again
    transfer_time_s: 0.1            # bumpless transfer between two settings of the damper
