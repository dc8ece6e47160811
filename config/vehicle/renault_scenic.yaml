# Renault Scenic quarter car, linearized parameters identified on the real car
# (docs/method.md Section 1, after Poussot-Vassal, Sename, Dugard et al.). SI units.
vehicle:
  name: renault_scenic
  sprung_mass_kg: 315.0          # m_s, a quarter of the chassis
  unsprung_mass_kg: 37.5         # m_us, wheel, hub, brake
  spring_stiffness_n_m: 29500.0  # k, suspension stiffness referred to the wheel
  damping_n_s_m: 1500.0          # c, passive damping referred to the wheel (also c0)
  tire_stiffness_n_m: 208000.0   # k_t, radial tire stiffness
  deflection_min_m: -0.09        # z_def bound in compression (from static equilibrium)
  deflection_max_m: 0.05         # z_def bound in rebound
  gravity_m_s2: 9.81
