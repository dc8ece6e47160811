# A continuously controllable (semi-active) damper for the quarter car of renault_scenic.yaml,
# referred to the wheel, loaded by suspension_core.damper.load_damper_map (docs/semi-active.md).
# Linear between the softest and the hardest setting: u = -c z_def', c_min <= c <= c_max.
# The passive car's damper (1500 N s/m) lies inside the range. The figures are estimates in the
# range of production continuously variable valve dampers (a soft setting a fifth of the passive
# damping, a hard one between two and three times it, a valve time constant around 10 ms, a
# coil current up to 1.6 A into a few ohms), not the data sheet of one damper.
semi_active_damper:
  name: cdc_linear
  c_min_n_s_m: 300.0          # softest setting [N s/m]
  c_max_n_s_m: 4000.0         # hardest setting [N s/m]
  command: damping            # damping: the command is c [N s/m]; current: the valve current [A]
  current_min_a: 0.0          # the softest setting's current
  current_max_a: 1.6          # the hardest setting's current (the level is linear in the current)
  response_time_s: 0.01       # first-order time constant of the valve after a command [s]
  coil_resistance_ohm: 4.0    # electrical power drawn i^2 R [Ohm]
