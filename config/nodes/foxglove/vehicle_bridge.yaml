# Foxglove bridge for the full vehicle (docs/full-vehicle.md, "The graph"): every corner's
# measurement, command and controller status, and the chassis state.
#   ros2 run suspension_control foxglove_bridge --ros-args \
#       --params-file config/nodes/foxglove/vehicle_bridge.yaml
# Layout: config/foxglove/full_vehicle.json (docs/foxglove.md).
foxglove_bridge:
  ros__parameters:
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
    host: 127.0.0.1
    port: 8765
    qos_depth: 100
    server_name: suspension_control (full vehicle)
