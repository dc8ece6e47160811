# A smoothed (1 - cos) bump 5 cm high and 1 m long, driven over at 10 m/s.
scenario:
  name: bump
  description: "Smoothed 5 cm bump, 1 m long, at 10 m/s, at t = 1 s"
  duration_s: 4.0
  road:
    type: bump
    height_m: 0.05        # peak height [m]
    length_m: 1.0         # bump length along the road [m]
    speed_m_s: 10.0       # vehicle speed [m/s]
    start_time_s: 1.0
