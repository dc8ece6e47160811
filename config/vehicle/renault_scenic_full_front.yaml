# The front axle's corner of the full vehicle as a quarter car: front_left of
# renault_scenic_full.yaml (its sprung-mass share, 364.9 kg, and the corner's own values), read
# from that file by suspension_core.vehicle.load_vehicle. The front right corner is its mirror
# image, so one file serves the front axle: the vehicle_file of its designs
# (config/design/full_vehicle/front_*.yaml) and of its controllers
# (config/nodes/controller/full_vehicle/front_*.yaml).
vehicle:
  corner_of: renault_scenic_full.yaml   # relative to this file's folder
  corner: front_left
