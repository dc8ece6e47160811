# Semi-active LPV (docs/design.md "Semi-active LPV", after Poussot-Vassal et al. 2008): the LPV file
# config/controllers/semi_lpv.yaml scheduled on the damper's saturation, its request projected on the
# damper's map. The parameter (the file's `saturation`, 0..1) moves toward 0 while the damper can give
# what the controller asked for at the previous sample, toward 1 (W_u x100: the passive car's law)
# while it falls short by saturation_force_n or more; docs/controller.md "Semi-active strategies".
controller_node:
  ros__parameters:
    strategy: semi_lpv
    controller_file: config/controllers/semi_lpv.yaml
    rho_min: 0.0                    # the file's saturation bounds
    rho_max: 1.0
    saturation_deadband_n: 10.0     # a shortfall up to 10 N is none (a damper gives nothing at rest)
    saturation_force_n: 200.0       # a shortfall of 200 N or more is full saturation
    saturation_attack_time_constant_s: 0.005
    saturation_release_time_constant_s: 0.02
    anti_windup: auto
    damper_file: config/vehicle/semi_active_damper.yaml   # the damper it sets: the plant's (actuator_semi_active.yaml)
    vehicle_file: config/vehicle/renault_scenic.yaml
    mode: realtime                  # realtime (own 1 kHz loop) or lockstep (one update per measurement)
    sample_time_s: 0.001
    measurement_topic: /suspension/measurement
    command_topic: /suspension/force_command
    status_topic: /suspension/controller_status
    status_rate_hz: 10.0
    force_limit_n: 10000.0          # a guard only: the damper's map bounds the force
    failsafe_damping_n_s_m: 1500.0  # fail-safe: the damper set to the passive c
    stale_timeout_s: 0.02
    deflection_margin_m: 0.02
    max_deflection_rate_m_s: 5.0
    max_sprung_accel_m_s2: 200.0
    recovery_samples: 20
    transfer_time_s: 0.1
