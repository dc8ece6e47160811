# Plant node parameters: two_dof backend, lockstep pacing (docs/plant.md).
#   ros2 run quarter_car_sim plant_node --ros-args --params-file config/nodes/plant/plant_two_dof.yaml
# Paths are relative to the repository root (or the current directory).
plant_node:
  ros__parameters:
    backend: two_dof                      # two_dof | mujoco
    vehicle_file: config/vehicle/renault_scenic.yaml
    scenario_file: config/scenarios/step_reference.yaml
    tables: ""                         # e.g. config/vehicle/suspension_tables.yaml; "": linear spring
    geometry_file: config/vehicle/mujoco_geometry.yaml  # mujoco backend only
    pacing: lockstep                  # lockstep | realtime
    lockstep_timeout_s: 0.5            # lockstep: wait for each answer this long, then count a timeout
    controller_loss_timeout_s: 1.0     # lockstep: no answer this long = controller lost
    on_controller_loss: stop           # stop (end the run, exit 1) | failsafe (go on at full speed)
    recorder_window_steps: 0           # lockstep: max steps ahead of the recorder's bag; 0: no recorder to wait for
    recorder_timeout_s: 10.0           # lockstep: exit 1 if the recorder does not catch up within this
    watchdog_timeout_s: 0.02           # realtime: fail-safe force after this long without a command
    resume_ramp_time_s: 0.1            # after a fail-safe: returning commands rate-limited (0: not)
    command_publishers: 1              # more on the command topic = another graph on the domain: exit 1
    late_tolerance_s: 0.0005           # realtime: a step this much past its deadline is late
    wait_for_subscribers: 1            # measurement subscriptions to wait for (0: start at once)
    startup_timeout_s: 30.0
    force_bound_n: 3000.0              # actuator force bound |F| [N]
    actuator_bandwidth_hz: 0.0         # first-order lag bandwidth [Hz]; 0: ideal actuator
    duration_s: 0.0                    # 0: the scenario's duration
    measurement_topic: /suspension/measurement
    command_topic: /suspension/force_command
    clock_topic: /clock
