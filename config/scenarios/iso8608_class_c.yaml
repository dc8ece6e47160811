# An ISO 8608 class C (average) random road at 20 m/s (72 km/h), seeded.
scenario:
  name: iso8608_class_c
  description: "ISO 8608 class C random road at 20 m/s, seed 1, 20 s"
  duration_s: 20.0
  road:
    type: iso8608
    road_class: C          # A .. H; nominal Gd(n0) (C: 256e-6 m^3 at n0 = 0.1 cycles/m)
    speed_m_s: 20.0
    seed: 1
    length_m: 500.0        # generated profile length (periodic beyond) [m]
    spacing_m: 0.01        # grid spacing [m]
    n_min_cycles_m: 0.011  # generated band of spatial frequencies [cycles/m]
    n_max_cycles_m: 2.83
    waviness: 2.0
    start_time_s: 0.0
    fade_in_s: 1.0
