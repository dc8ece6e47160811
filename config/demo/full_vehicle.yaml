# The full vehicle (`ros2 run suspension_control demo --config config/demo/full_vehicle.yaml`):
# the MuJoCo full vehicle (vehicle_plant_node) on a speed bump (pitch) and on the ISO 8608
# two-track road, for passive, LTI comfort and LPV corners (one controller_node per corner,
# each in its corner's namespace, the axle's params file) and the modal Skyhook (one node for
# the whole vehicle), in lockstep, each run recorded to MCAP, then the runs of each scenario
# analysed. Bags, logs and the report of a scenario go to <output_dir>/<scenario label>/.
# Paths are found as in config/demo/bump_comparison.yaml (this file's folder, the current
# folder, the repository root); outputs are relative to the repository root.
demo:
  output_dir: out/demo_full_vehicle
  pacing: lockstep
  scenarios:
    - label: speed_bump
      scenario_file: config/scenarios/full_vehicle/speed_bump_10ms.yaml    # 4 s: the bump at 1 s, rear 0.27 s later
    - label: iso8608_c
      scenario_file: config/scenarios/full_vehicle/iso8608_class_c_two_track.yaml
      duration_s: 6.0         # 1 s fade-in, then 5 s (100 m) of class C: the whole demo within 3 minutes
  plant:
    package: quarter_car_sim
    executable: vehicle_plant_node
    params_file: config/nodes/plant/vehicle_mujoco.yaml
    wait_for_subscribers: 2   # per corner's measurement topic: its controller (or the modal node) and the recorder
    overrides:
      recorder_window_steps: 500
      wait_for_chassis_subscribers: 1   # the recorder
  # The namespace each corner's controller_node starts in (-r __ns:=...); the plant's
  # corner_namespaces must list the same, in this order (checked before any process starts).
  corners:
    front_left: /front_left
    front_right: /front_right
    rear_left: /rear_left
    rear_right: /rear_right
  recorder:
    package: suspension_control
    executable: recorder
    params_file: config/nodes/recording/recorder.yaml
    overrides:
      stop_after_idle_s: 2.0
      # Every corner's measurement, command and status, and the chassis. Not /clock: the
      # measurement stamps are the simulation time already, and 1,000 /clock messages per
      # simulated second would only slow the lockstep loop.
      topics: [/front_left/suspension/measurement, /front_left/suspension/force_command,
               /front_left/suspension/controller_status,
               /front_right/suspension/measurement, /front_right/suspension/force_command,
               /front_right/suspension/controller_status,
               /rear_left/suspension/measurement, /rear_left/suspension/force_command,
               /rear_left/suspension/controller_status,
               /rear_right/suspension/measurement, /rear_right/suspension/force_command,
               /rear_right/suspension/controller_status,
               /suspension/chassis_state]
      types: [suspension_msgs/msg/PlantMeasurement, suspension_msgs/msg/ForceCommand,
              suspension_msgs/msg/ControllerStatus,
              suspension_msgs/msg/PlantMeasurement, suspension_msgs/msg/ForceCommand,
              suspension_msgs/msg/ControllerStatus,
              suspension_msgs/msg/PlantMeasurement, suspension_msgs/msg/ForceCommand,
              suspension_msgs/msg/ControllerStatus,
              suspension_msgs/msg/PlantMeasurement, suspension_msgs/msg/ForceCommand,
              suspension_msgs/msg/ControllerStatus,
              suspension_msgs/msg/ChassisState]
  # The progress line follows the recorder's progress (every run has a recorder, whatever its
  # controllers): the front-left measurements written so far, one per 1 ms sample.
  progress:
    recorder_progress_topic: /suspension/recorder_progress
    counted_topic: /front_left/suspension/measurement
    sample_time_s: 0.001
  # Node parameter names the demo sets on top of the params files (the vehicle's plant has
  # one backend: no plant_backend).
  parameter_names:
    plant_scenario: scenario_file
    plant_pacing: pacing
    plant_wait_for_subscribers: wait_for_subscribers
    controller_pacing: mode
    recorder_output: output_path
  runs:
    - label: passive
      corner_params:
        front_left: config/nodes/controller/full_vehicle/front_passive.yaml
        front_right: config/nodes/controller/full_vehicle/front_passive.yaml
        rear_left: config/nodes/controller/full_vehicle/rear_passive.yaml
        rear_right: config/nodes/controller/full_vehicle/rear_passive.yaml
    - label: lti_comfort
      corner_params:
        front_left: config/nodes/controller/full_vehicle/front_lti_comfort.yaml
        front_right: config/nodes/controller/full_vehicle/front_lti_comfort.yaml
        rear_left: config/nodes/controller/full_vehicle/rear_lti_comfort.yaml
        rear_right: config/nodes/controller/full_vehicle/rear_lti_comfort.yaml
    - label: lpv
      corner_params:
        front_left: config/nodes/controller/full_vehicle/front_lpv.yaml
        front_right: config/nodes/controller/full_vehicle/front_lpv.yaml
        rear_left: config/nodes/controller/full_vehicle/rear_lpv.yaml
        rear_right: config/nodes/controller/full_vehicle/rear_lpv.yaml
    - label: modal_skyhook    # heave, pitch and roll Skyhook forces distributed to the corners: one node
      controller:               # (lockstep only: no pacing parameter)
        package: suspension_control
        executable: modal_skyhook_node
        params_file: config/nodes/controller/full_vehicle/modal_skyhook.yaml
      plant_overrides:
        wait_for_chassis_subscribers: 2   # the recorder and the modal node (its pitch and roll rates)
  # Vertex-controller files the corner params files name: synthesized from these designs if missing.
  controller_files:
    config/controllers/full_vehicle/front_lti_comfort.yaml: config/design/full_vehicle/front_lti_comfort.yaml
    config/controllers/full_vehicle/rear_lti_comfort.yaml: config/design/full_vehicle/rear_lti_comfort.yaml
    config/controllers/full_vehicle/front_lpv.yaml: config/design/full_vehicle/front_lpv.yaml
    config/controllers/full_vehicle/rear_lpv.yaml: config/design/full_vehicle/rear_lpv.yaml
