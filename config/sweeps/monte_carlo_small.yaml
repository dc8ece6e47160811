# A small Monte Carlo sweep (docs/sweeps.md, "Monte Carlo"): 24 cars drawn around the Renault
# Scenic quarter car (its 315 kg sprung mass from 15 kg lighter to 100 kg heavier, worn dampers,
# tire pressure, a 15-40 Hz actuator, sensor noise), each with passive and the three active
# strategies (the comfort LTI, the LPV and Skyhook): 96 tasks, about 30 s on two cores (the
# embedded cluster's start included). Run:
#   ros2 run suspension_control sweep config/sweeps/monte_carlo_small.yaml --output out/sweep_small
sweep:
  kind: monte_carlo
  samples: 24
  seed: 16
  vehicle_file: config/vehicle/renault_scenic.yaml
  strategies:
    - {name: passive}
    - {name: lti, controller_file: config/controllers/lti_comfort.yaml}
    - {name: lpv, params_file: config/nodes/controller/lpv.yaml}
    - {name: skyhook}
  nominal:
    actuator_bandwidth_hz: 20.0     # config/vehicle/actuator_active_20hz.yaml
  parameters:
    sprung_mass_kg: {distribution: uniform, low: 300.0, high: 415.0}       # 315 kg nominal: -15 kg to +100 kg
    unsprung_mass_kg: {distribution: normal, mean: 37.5, std: 2.0}
    spring_stiffness_n_m: {distribution: normal, mean: 29500.0, std: 1500.0}
    damping_n_s_m: {distribution: uniform, low: 1000.0, high: 1600.0}      # worn to new
    tire_stiffness_n_m: {distribution: lognormal, mean: 208000.0, std: 15000.0}   # tire pressure
    actuator_bandwidth_hz: {distribution: uniform, low: 15.0, high: 40.0}
    deflection_noise_m: {distribution: uniform, low: 0.0, high: 0.0005}
    accel_noise_m_s2: {distribution: uniform, low: 0.0, high: 0.2}
  step: {time_s: 1.0, height_m: -0.04, duration_s: 3.0}
  road: {road_class: C, speed_m_s: 20.0, seed: 1, duration_s: 8.0}
