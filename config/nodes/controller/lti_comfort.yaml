# LTI H-infinity controller, comfort-optimal design (one-vertex file): u = u_hinf - c0 z_def'.
controller_node:
  ros__parameters:
    strategy: lti
    controller_file: config/controllers/lti_comfort.yaml
    anti_windup: auto               # conditioned (Hanus) when the file allows it, else none
    divergence_force_factor: 10.0   # |C x| (state part of u_hinf) > 10 * force_limit_n: diverged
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
