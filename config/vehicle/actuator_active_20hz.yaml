# An active suspension actuator for the quarter car of renault_scenic.yaml, referred to the
# wheel, loaded by quarter_car_sim.actuator.load_actuator_file (docs/plant.md, "Actuators:
# ideal, lagged, semi-active"); the plant node takes it as actuator_file.
# The figures are estimates, not the data sheet of one actuator: the force bound is the
# stack's design bound (config/nodes/plant/plant_two_dof.yaml force_bound_n); a 20 Hz
# first-order bandwidth lies above the car's body (1.4 Hz) and wheel-hop (12.7 Hz) modes
# (from the masses and stiffnesses of renault_scenic.yaml), in the few tens of hertz of
# electro-hydraulic and electromagnetic suspension actuators; 0.7 of the power drawn
# reaching the suspension is an estimate for a motor, drive and transmission chain; no
# regeneration (the power absorbed is dissipated).
actuator:
  kind: active
  force_bound_n: 3000.0        # largest force |u| [N]
  bandwidth_hz: 20.0           # corner frequency of the lag [Hz] (left out: no lag)
  order: 1                     # 1: first-order lag; 2: second order (then damping_ratio)
  efficiency: 0.7              # drawn = u v / 0.7 while the actuator does work (u v > 0)
  regeneration_efficiency: 0.0 # drawn = u v * this while it absorbs (u v < 0): dissipated
