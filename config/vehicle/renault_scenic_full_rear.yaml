# The rear axle's corner of the full vehicle as a quarter car: rear_left of
# renault_scenic_full.yaml (its sprung-mass share, 265.1 kg, and the corner's own values), read
# from that file by suspension_core.vehicle.load_vehicle. The rear right corner is its mirror
# image, so one file serves the rear axle: the vehicle_file of its designs
# (config/design/full_vehicle/rear_*.yaml) and of its controllers
# (config/nodes/controller/full_vehicle/rear_*.yaml).
vehicle:
  corner_of: renault_scenic_full.yaml   # relative to this file's folder
  corner: rear_left
