# A payload on a flat road: a 100 kg passenger gets in (suspension_core.payload). Its
# weight acts on the chassis; heights and deflection stay relative to the unloaded
# static equilibrium, so the passive car settles at z_def = -m g / k = -33.3 mm.
scenario:
  name: payload_100kg
  description: "100 kg payload (a passenger getting in) ramped in over 2 s from t = 1 s, flat road, 10 s"
  duration_s: 10.0
  road:
    type: flat
    height_m: 0.0         # level road [m]
  payload:
    mass_kg: 100.0        # payload mass [kg]: force -mass_kg * g on the chassis
    start_time_s: 1.0     # the load starts to come on [s]
    ramp_time_s: 2.0      # half-cosine ramp [s] (0: all at once)
