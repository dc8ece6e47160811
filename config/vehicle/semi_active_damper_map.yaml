# A semi-active damper given by its force-velocity curves at the softest and the hardest
# setting (a test-bench map), referred to the wheel, actuator convention (u > 0 pushes the
# chassis up: the damper's force opposes the deflection rate, u v <= 0). Rebound (rate > 0)
# harder than compression, a knee at 0.1 m/s where the blow-off valves open. Loaded by
# suspension_core.damper.load_damper_map; commanded by the valve current. Shape estimated
# after published continuously variable damper maps, not one damper's data.
semi_active_damper:
  name: cdc_map
  force_velocity_map:
    rate_m_s:     [-1.0,  -0.1,  0.0,   0.1,   1.0]
    soft_force_n: [ 250.0,  40.0, 0.0,  -50.0, -350.0]
    hard_force_n: [2400.0, 300.0, 0.0, -450.0, -3600.0]
  command: current
  current_min_a: 0.3
  current_max_a: 1.6
  response_time_s: 0.012
  coil_resistance_ohm: 4.0
