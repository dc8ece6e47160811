# Replay node (ros2 run suspension_control replay <file.mcap> --ros-args --params-file this).
# Command-line options (--rate, --start-offset, --topics, --clock) override these.
replay:
  ros__parameters:
    bag_path: ""               # the .mcap file (or give it as the first argument)
    rate: 1.0                  # playback speed factor
    start_offset_s: 0.0        # skip this much of the bag's beginning [s]
    topics: [""]               # topics to republish; [""] = all
    clock_hz: 0.0              # publish /clock at this rate (0 = no /clock)
    clock_source: log          # /clock time: "log" = recorded receive time (as rosbag2), "header" = header stamps
    qos_depth: 1000            # keep-last depth of the publishers (reliability/durability as recorded)
    wait_for_subscribers: 0    # wait until every publisher has this many subscribers (max startup_timeout_s)
    startup_timeout_s: 10.0
    start_delay_s: 0.5         # pause after creating the publishers, for discovery [s]
