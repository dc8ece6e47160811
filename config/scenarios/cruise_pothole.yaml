# Cruise then event: an ISO 8608 class B (good) random road at 20 m/s (72 km/h) with a
# -4 cm road step at t = 10 s on top of it (a `sum` road: the heights add up).
scenario:
  name: cruise_pothole
  description: "ISO 8608 class B road at 20 m/s, seed 1, with a -4 cm step at t = 10 s, 20 s"
  duration_s: 20.0
  road:
    type: sum
    roads:
      - type: iso8608
        road_class: B      # A .. H; nominal Gd(n0) (B: 64e-6 m^3 at n0 = 0.1 cycles/m)
        speed_m_s: 20.0
        seed: 1
        length_m: 500.0    # generated profile length (periodic beyond) [m]; 20 s at 20 m/s = 400 m
        start_time_s: 0.0
        fade_in_s: 1.0     # the car starts at rest
      - type: step
        time_s: 10.0       # time of the step [s]
        height_m: -0.04    # step height [m] (negative: the road drops)
        rise_time_s: 0.0   # ideal step
