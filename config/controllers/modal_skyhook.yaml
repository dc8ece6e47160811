# The modal Skyhook of the full vehicle (suspension_core/modal_skyhook.py, docs/full-vehicle.md
# "Modal Skyhook"): F_heave = -c_z z', M_pitch = -c_theta theta', M_roll = -c_phi phi', shared by
# the four corners with the minimum-norm distribution, plus -c0 d' per corner; the actuators
# replace the dampers.
#
# Tuning (python tools/tune_modal_skyhook.py reproduces it): the linear 7-DOF car closed by the
# law, sampled at 1 ms, on config/scenarios/full_vehicle/iso8608_class_c_two_track.yaml (class C,
# 20 m/s, 20 s). Objective: J = a_w,seat / passive + RMS(theta') / passive + RMS(phi') / passive
# (a_w: the seat's vertical acceleration, ISO 2631-1 Wk; passive car: the 7-DOF with its 1500 N s/m
# dampers, J = 3). Constraints (penalties, all met): every corner's RMS deflection <= the passive
# car's largest (11.5 mm), every corner's RMS force <= 1000 N (a third of the 3000 N bound), every
# corner's peak force on config/scenarios/full_vehicle/speed_bump_10ms.yaml <= 3000 N. Search: from
# the three gains 0, a 1-D grid per gain in turn (the mode's skyhook damping ratio c / (2 sqrt(K M))
# in 0, 0.1 .. 2.0), until none moves. c0 and tau fixed (below).
# Result: J = 1.443. Seat a_w 0.608 x passive, RMS pitch rate 0.523 x, RMS roll rate 0.313 x,
# RMS deflection 0.993 x, RMS tire load change 1.24 x (road holding pays); RMS force 365 N, peak 1177 N
# on the road, 2803 N on the bump (bump: peak pitch rate 0.559 x, seat a_w 0.738 x passive).
# The roll gain ends on the grid's edge (2.0 x critical): more roll damping still lowers J.
modal_skyhook:
  vehicle_file: config/vehicle/renault_scenic_full.yaml
  heave_damping_n_s_m: 12193.0       # c_z, ratio 0.5 of 2 sqrt(4 k m_s) = 24387 N s/m
  pitch_damping_n_m_s_rad: 26280.0   # c_theta, ratio 0.6 of 2 sqrt(sum k x^2 I_yy) = 43800 N m s/rad
  roll_damping_n_m_s_rad: 26128.0    # c_phi, ratio 2.0 of 2 sqrt((sum k y^2 + bars) I_xx) = 13064 N m s/rad
  passive_damping_n_s_m: 666.7       # c0: the quarter car's Skyhook's passive part, (1 - alpha) c_sky
                                     # (config/controllers/skyhook.yaml: 0.0556 x 12000 N s/m)
  velocity_estimator_time_constant_s: 1.0   # the quarter car's Skyhook's leaky integrator (0.16 Hz)
