# Recorder node (ros2 run suspension_control recorder --ros-args --params-file this).
# docs/recording-analysis.md describes every parameter.
recorder:
  ros__parameters:
    output_path: ""                 # .mcap file; "" = run_<UTC date-time>.mcap in the current folder
    overwrite: false                # refuse to replace an existing file
    topics: ["/suspension/measurement", "/suspension/force_command", "/suspension/controller_status"]
    # One type per topic ("pkg/msg/Type"); "" = take it from the ROS graph once a publisher appears.
    types: ["suspension_msgs/msg/PlantMeasurement", "suspension_msgs/msg/ForceCommand",
            "suspension_msgs/msg/ControllerStatus"]
    qos_depth: 1000                 # reliable, keep-last history per topic (deep: a VM stall loses nothing)
    stop_after_idle_s: 0.0          # stop by itself after this long without messages once some came; 0 = never
    flush_interval_s: 0.5           # close the open chunk at least this often (what a SIGKILL can lose)
    compression: zstd               # zstd, lz4 or none
    chunk_size_bytes: 1048576
    executor: events                # events (cheaper per message) or single (SingleThreadedExecutor)
    # RecorderProgress (messages written per topic) for a lockstep plant's flow control; "" = none.
    progress_topic: /suspension/recorder_progress
    progress_every_messages: 100    # publish each time the messages written cross a multiple of this (and every 0.1 s)
    # Log time of each message: "stamp" = its header stamp in simulation time (a message without one: the
    # simulation time reached), so a lockstep run's bag replays at rate 1 in real time; "receive" = the
    # receive time on the node clock, as rosbag2 (wall clock; /clock with use_sim_time).
    log_time: stamp
