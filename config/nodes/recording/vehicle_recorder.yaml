# Recorder parameters for the full vehicle (docs/full-vehicle.md, "The graph"): every corner's
# measurement, command and controller status, and the chassis state.
#   ros2 run suspension_control recorder --ros-args \
#       --params-file config/nodes/recording/vehicle_recorder.yaml -p output_path:=run.mcap
# The other parameters as config/nodes/recording/recorder.yaml (docs/recording-analysis.md).
recorder:
  ros__parameters:
    output_path: ""                 # .mcap file; "" = run_<UTC date-time>.mcap in the current folder
    overwrite: false
    topics: [/suspension/chassis_state,
             /front_left/suspension/measurement, /front_left/suspension/force_command,
             /front_left/suspension/controller_status,
             /front_right/suspension/measurement, /front_right/suspension/force_command,
             /front_right/suspension/controller_status,
             /rear_left/suspension/measurement, /rear_left/suspension/force_command,
             /rear_left/suspension/controller_status,
             /rear_right/suspension/measurement, /rear_right/suspension/force_command,
             /rear_right/suspension/controller_status]
    types: [suspension_msgs/msg/ChassisState,
            suspension_msgs/msg/PlantMeasurement, suspension_msgs/msg/ForceCommand,
            suspension_msgs/msg/ControllerStatus,
            suspension_msgs/msg/PlantMeasurement, suspension_msgs/msg/ForceCommand,
            suspension_msgs/msg/ControllerStatus,
            suspension_msgs/msg/PlantMeasurement, suspension_msgs/msg/ForceCommand,
            suspension_msgs/msg/ControllerStatus,
            suspension_msgs/msg/PlantMeasurement, suspension_msgs/msg/ForceCommand,
            suspension_msgs/msg/ControllerStatus]
    qos_depth: 1000
    stop_after_idle_s: 0.0
    flush_interval_s: 0.5
    compression: zstd
    chunk_size_bytes: 1048576
    executor: events
    progress_topic: /suspension/recorder_progress
    progress_every_messages: 100
    log_time: stamp
