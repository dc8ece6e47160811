# H-infinity design file (docs/design.md). Run: synthesize config/design/semi_lpv.yaml
design:
  name: semi_lpv
  # The semi-active LPV (after Poussot-Vassal, Sename, Dugard, Gaspar, Szabo, Bokor, "A new
  # semi-active suspension control strategy through LPV technique", Control Engineering Practice,
  # 2008; docs/design.md, "Semi-active LPV"): the comfort weighting of lti_comfort.yaml, with the
  # weight on the control input W_u scheduled on the damper's saturation, the measured distance
  # between the controller's last request and the force the damper could give
  # (runtime/scheduling.py, SaturationScheduler). saturation = 0: the request was realizable,
  # W_u as designed (the comfort controller); saturation = 1: it was not, W_u 100 times larger,
  # and the controller gives up using the damper (u_hinf ~ 0: the request is the c0 damper's,
  # inside the damper's range). Each end is its own LTI design, the outputs blended and the blend
  # verified for any rate of the saturation (method: interpolated).
  scheduling:
    parameters: {saturation: [0.0, 1.0]}
    rho1: 0.2
    rho2: 0.2
    u_gain_factor: {at_min: 1.0, at_max: 100.0}
    method: interpolated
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
  # No actuator block: the option is an active actuator's lag on the whole force, while a damper
  # held at one setting gives -c v at once; only its setting follows the command with the valve's
  # 10 ms (docs/design.md, "Semi-active LPV").
  synthesis:
    # Re-solve with gamma <= (1 + r) gamma_opt for better-conditioned controllers
    # (slower controller poles, implementable at 1 kHz): docs/design.md quantifies it.
    gamma_relaxation: 0.02
  discretization: {sample_time_s: 0.001, method: tustin}
  output: ../controllers/semi_lpv.yaml
