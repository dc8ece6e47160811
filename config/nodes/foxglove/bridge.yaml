# Foxglove bridge for the quarter car (ros2 run suspension_control foxglove_bridge --ros-args --params-file this).
# docs/foxglove.md describes every parameter; connect the Foxglove app to ws://localhost:8765.
foxglove_bridge:
  ros__parameters:
    topics: ["/suspension/measurement", "/suspension/force_command", "/suspension/controller_status"]
    # One type per topic ("pkg/msg/Type"); "" = take it from the ROS graph once a publisher appears.
    types: ["suspension_msgs/msg/PlantMeasurement", "suspension_msgs/msg/ForceCommand",
            "suspension_msgs/msg/ControllerStatus"]
    host: 127.0.0.1                 # loopback only; the app runs on this machine
    port: 8765                      # 0 = any free port (logged at start)
    qos_depth: 100                  # reliable, keep-last history per topic
    server_name: suspension_control
