# A small design sweep (docs/sweeps.md, "Design sweeps"): the comfort LTI design of
# config/design/lti_comfort.yaml over 4 values of rho1 and 2 of the control weight u_gain, rho2
# at 0.5: 8 syntheses, each point's criterion terms and gamma, and the optimum of each reference
# weighting. Run:
#   ros2 run suspension_control sweep config/sweeps/design_small.yaml --output out/sweep_design
sweep:
  kind: design
  design_file: config/design/lti_comfort.yaml
  grid:
    rho1: {start: 0.1, stop: 1.0, points: 4}
    rho2: [0.5]
    weights.u_gain: [0.05, 0.1]
