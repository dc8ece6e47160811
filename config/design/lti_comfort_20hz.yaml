# H-infinity design file (docs/design.md). Run: synthesize config/design/lti_comfort_20hz.yaml
design:
  name: lti_comfort_20hz
  # The comfort design of lti_comfort.yaml (same rho, weights and measurements) for an active
  # actuator of 20 Hz bandwidth (config/vehicle/actuator_active_20hz.yaml): the synthesis, the
  # verification and the criterion see the lag between the controller's output and the force
  # (docs/design.md, "Actuator bandwidth").
  rho: {rho1: 0.2, rho2: 0.2}
  vehicle_file: ../vehicle/renault_scenic.yaml
  weights:
    # Unit convention of the published weight values (docs/method.md Sections 3 and 8): lengths
    # in m, forces in kN, i.e. W_u = 5e-2 per kN (5e-5 per N). Chosen from the criterion maps
    # (docs/design.md): read in SI (N) the controller is ~0.
    units: {length_unit: m, force_unit: kN}
    zs_gain: 10.0          # W_zs = zs_gain rho1 / (s / (2 pi zs_cutoff_hz) + 1)
    zs_cutoff_hz: 6.0
    zdef_gain: 20.0        # W_zdef = zdef_gain rho2 / (s / (2 pi zdef_cutoff_hz) + 1)
    zdef_cutoff_hz: 1.0
    u_gain: 5.0e-2         # W_u
    road_gain: 7.0e-3      # z_r = W_zr w1
    noise_gain: 1.0e-4     # n = W_n w2
  measurement:
    # Chassis acceleration as a second measurement (through a leaky integrator: an absolute
    # velocity above 0.2 Hz) and a 1 Hz washout on the deflection: the controller has no DC
    # output, so the car keeps its whole static spring and carries a payload like the passive
    # car (docs/design.md, "What the controller measures").
    deflection_washout_hz: 1.0
    chassis_acceleration: true
    acceleration_cutoff_hz: 0.2
    acceleration_noise_gain: 1.0e-3   # m/s, in the weights' length unit per second
  actuator:
    # F / u = 1 / (s / (2 pi bandwidth_hz) + 1): the actuator carries the whole request u_hinf - c0 z_def'.
    bandwidth_hz: 20.0
    order: 1
  synthesis:
    # Re-solve with gamma <= (1 + r) gamma_opt for better-conditioned controllers
    # (slower controller poles, implementable at 1 kHz): docs/design.md quantifies it.
    gamma_relaxation: 0.02
  discretization: {sample_time_s: 0.001, method: tustin}
  output: ../controllers/lti_comfort_20hz.yaml
