# The modal Skyhook: one node for the four corners, in place of the four controller nodes
# (docs/full-vehicle.md "Modal Skyhook"). Lockstep: it answers each sample once it holds the
# chassis state and the four corners' measurements.
/**:
  ros__parameters:
    modal_skyhook_file: config/controllers/modal_skyhook.yaml
    corner_namespaces: ["/front_left", "/front_right", "/rear_left", "/rear_right"]
    measurement_topic: suspension/measurement    # relative to each corner namespace
    command_topic: suspension/force_command
    chassis_topic: /suspension/chassis_state
    sample_time_s: 0.001
    force_limit_n: 3000.0           # each corner's command bound +- [N]
    failsafe_damping_n_s_m: 1500.0  # fail-safe passive damper [N s/m] (the reference c)
    missing_timeout_s: 0.1          # an incomplete sample is answered in fail-safe after this (plant: 0.5 s)
