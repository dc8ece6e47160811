# Full-vehicle plant node parameters: the MuJoCo full vehicle, lockstep pacing (docs/full-vehicle.md).
#   ros2 run quarter_car_sim vehicle_plant_node --ros-args --params-file config/nodes/plant/vehicle_mujoco.yaml
# One controller per corner, each in its corner's namespace:
#   ros2 run suspension_control controller_node --ros-args -r __ns:=/front_left \
#       --params-file config/nodes/controller/full_vehicle/front_lpv.yaml
# Paths are relative to the repository root (or the current directory).
vehicle_plant_node:
  ros__parameters:
    vehicle_file: config/vehicle/renault_scenic_full.yaml
    scenario_file: config/scenarios/full_vehicle/speed_bump_10ms.yaml   # a two-track scenario
    geometry_file: config/vehicle/mujoco_geometry.yaml   # the corners' double wishbones (all four alike)
    anti_roll_bars: true               # the vehicle file's front and rear bars; false: none
    corner_namespaces: [/front_left, /front_right, /rear_left, /rear_right]
    measurement_topic: suspension/measurement      # per corner, in its namespace
    command_topic: suspension/force_command        # per corner, in its namespace
    chassis_topic: /suspension/chassis_state
    wait_for_subscribers: 1            # subscriptions to wait for on each corner's measurement topic
    wait_for_chassis_subscribers: 0    # subscriptions to wait for on the chassis topic (the recorder: 1)
    pacing: lockstep                   # lockstep | realtime
    lockstep_timeout_s: 0.5            # lockstep: wait for the four answers this long, then count a timeout
    controller_loss_timeout_s: 1.0     # lockstep: no answer this long = controller lost (the corner named)
    on_controller_loss: stop           # stop (end the run, exit 1) | failsafe (go on at full speed)
    recorder_window_steps: 0           # lockstep: max steps ahead of the recorder's bag; 0: no recorder to wait for
    recorder_timeout_s: 10.0
    watchdog_timeout_s: 0.02           # realtime: a corner's fail-safe force after this long without its command
    resume_ramp_time_s: 0.1
    command_publishers: 1              # per corner command topic; more = another graph on the domain: exit 1
    late_tolerance_s: 0.0005
    startup_timeout_s: 30.0
    force_bound_n: 3000.0              # each corner's actuator force bound |F| [N]
    actuator_bandwidth_hz: 0.0
    duration_s: 0.0                    # 0: the scenario's duration
    clock_topic: /clock
