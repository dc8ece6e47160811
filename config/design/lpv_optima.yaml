# H-infinity design file (docs/design.md). Run: synthesize config/design/lpv_optima.yaml
design:
  name: lpv_optima
  # Polytopic LPV design along the straight segment between the two J_v optima of the
  # criterion maps (docs/design.md): theta = 0 is the road-holding optimum
  # (rho1, rho2) = (0.8, 1.0), theta = 1 the comfort optimum (0.15, 0.1), so that the
  # runtime's rho_max = comfort convention holds. rho1 and rho2 enter only the weight output
  # gains, linearly, so the generalized plant is affine in theta and the 2-vertex design
  # (common X, Y and gamma) holds for every theta in [0, 1].
  scheduling:
    parameters: {theta: [0.0, 1.0]}
    rho1: {at_min: 0.8, at_max: 0.15}   # linear in theta between its bounds
    rho2: {at_min: 1.0, at_max: 0.1}
  vehicle_file: ../vehicle/renault_scenic.yaml
  weights:
    # Same weights and unit convention as lpv.yaml (lengths in m, forces in kN).
    units: {length_unit: m, force_unit: kN}
    zs_gain: 10.0          # W_zs = zs_gain rho1 / (s / (2 pi zs_cutoff_hz) + 1)
    zs_cutoff_hz: 6.0
    zdef_gain: 20.0        # W_zdef = zdef_gain rho2 / (s / (2 pi zdef_cutoff_hz) + 1)
    zdef_cutoff_hz: 1.0
    u_gain: 5.0e-2         # W_u
    road_gain: 7.0e-3      # z_r = W_zr w1
    noise_gain: 1.0e-4     # n = W_n w2
  synthesis:
    gamma_relaxation: 0.02 # as lpv.yaml: controllers implementable at 1 kHz
  discretization: {sample_time_s: 0.001, method: tustin}
  output: ../controllers/lpv_optima.yaml
