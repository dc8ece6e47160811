# Skyhook: tuned law from the design (skyhook_file), chassis velocity estimated from the
# measured chassis acceleration by a leaky integrator (docs/controller.md).
controller_node:
  ros__parameters:
    strategy: skyhook
    skyhook_file: config/controllers/skyhook.yaml
    velocity_estimator_time_constant_s: 1.0   # high-pass corner 0.16 Hz
    vehicle_file: config/vehicle/renault_scenic.yaml
    mode: realtime                  # realtime (own 1 kHz loop) or lockstep (one update per measurement)
    sample_time_s: 0.001
    measurement_topic: /suspension/measurement
    command_topic: /suspension/force_command
    status_topic: /suspension/controller_status
    status_rate_hz: 10.0
    force_limit_n: 3000.0           # command bound +- [N]
    failsafe_damping_n_s_m: 1500.0  # fail-safe passive damper [N s/m] (the reference c)
    stale_timeout_s: 0.02           # real-time mode: no measurement for 20 ms = stale
    deflection_margin_m: 0.02       # out of range beyond the travel bounds by more than this
    max_deflection_rate_m_s: 5.0
    max_sprung_accel_m_s2: 200.0
    recovery_samples: 20            # good samples before the strategy takes over again
    transfer_time_s: 0.1            # bumpless transfer: adds <= 2 * 3000 N * 1 ms / 0.1 s = 60 N per sample
