# Nonlinear suspension characteristics of the quarter car, referred to the wheel
# (vertical force and travel at the wheel centre), relative to static equilibrium.
# Representative curves (the identified Renault ones are not public): replace them with
# measured data. Loaded by suspension_core.tables.load_suspension_tables.
#
# Convention: z_def = z_s - z_us (negative = compression), and
#   m_s z_s'' = -F_k(z_def) - F_c(z_def') + u
# F_k is the force beyond the static preload (F_k(0) = 0, strictly increasing);
# F_c is dissipative (F_c(v) v >= 0, positive rate = rebound). Linear between points,
# linear extrapolation beyond the ends.
suspension_tables:
  name: representative_progressive
  referred_to: wheel
  travel_min_m: -0.09       # hard end stop in compression (bump)
  travel_max_m: 0.05        # hard end stop in rebound
  spring:
    # Slope k = 29,500 N/m on [-0.06, 0.03] m; bump stops engage at -0.06 m (compression)
    # and +0.03 m (rebound) and stiffen quadratically, to 11 k at each travel bound.
    deflection_m: [-0.12, -0.11, -0.10, -0.09, -0.085, -0.08, -0.075, -0.07, -0.065, -0.06,
                   -0.04, -0.02, 0.0, 0.02, 0.03, 0.035, 0.04, 0.045, 0.05, 0.055, 0.06, 0.07]
    force_n: [-21240.0, -15536.7, -10816.7, -7080.0, -5580.4, -4326.7, -3318.8, -2556.7,
              -2040.4, -1770.0, -1180.0, -590.0, 0.0, 590.0, 885.0, 1216.9, 1917.5, 2986.9,
              4425.0, 6231.9, 8407.5, 13865.0]
  damper:
    # Slope c = 1,500 N s/m around 0; knee at -0.10 m/s in compression (then 700 N s/m)
    # and +0.15 m/s in rebound (then 1,200 N s/m): rebound firmer than compression.
    rate_m_s: [-1.5, -1.0, -0.5, -0.25, -0.1, -0.05, 0.0, 0.05, 0.1, 0.15, 0.3, 0.5, 1.0, 1.5]
    force_n: [-1130.0, -780.0, -430.0, -255.0, -150.0, -75.0, 0.0, 75.0, 150.0, 225.0, 405.0,
              645.0, 1245.0, 1845.0]
