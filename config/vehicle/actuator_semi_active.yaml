# A semi-active damper in place of the active actuator: the plant node's actuator_file
# (docs/plant.md, "Actuators: ideal, lagged, semi-active"). The damper's map, its command
# (damping or current), valve time constant and coil resistance are the damper file's,
# looked for next to this file first.
actuator:
  kind: semi_active
  damper_file: semi_active_damper.yaml
