# The reference scenario (docs/method.md, Section 6): a -4 cm road step at t = 5 s.
scenario:
  name: step_reference
  description: "Ideal -4 cm step in road height at t = 5 s, 10 s run"
  duration_s: 10.0
  road:
    type: step
    time_s: 5.0           # time of the step [s]
    height_m: -0.04       # step height [m] (negative: the road drops)
    initial_height_m: 0.0
    rise_time_s: 0.0      # 0: ideal step; > 0: half-cosine ramp over this time
