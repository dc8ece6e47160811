# A 5 cm deep pothole, 0.6 m long with 0.1 m smoothed edges, at 10 m/s.
scenario:
  name: pothole
  description: "Pothole 5 cm deep, 0.6 m long, at 10 m/s, at t = 1 s"
  duration_s: 4.0
  road:
    type: pothole
    depth_m: 0.05
    length_m: 0.6         # total length, edges included [m]
    edge_length_m: 0.1    # length of each half-cosine edge [m]
    speed_m_s: 10.0
    start_time_s: 1.0
