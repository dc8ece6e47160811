# A road profile read from a CSV file (distance_m,height_m here; time_s,height_m also works).
scenario:
  name: csv_example
  description: "Measured-style profile from csv_example_profile.csv at 15 m/s"
  duration_s: 4.0
  road:
    type: csv
    file: csv_example_profile.csv   # relative: to this file's folder, then cwd, then $SUSPENSION_ROOT
    speed_m_s: 15.0                 # needed for a distance_m profile
    start_time_s: 0.5
