# Semi-active dampers and actuator bandwidth
# (`ros2 run suspension_control demo --config config/demo/semi_active.yaml`): on the MuJoCo
# quarter car in lockstep, the passive car, the LPV controller (the best active controller of
# the bump comparison and the self-tuning tables of the README: comfort within 1 % of LTI comfort
# in cruise, deflection within 10 % of LTI road holding at events, never on a stop) with the
# ideal actuator and through the 20 Hz actuator, and four semi-active runs on the damper of
# config/vehicle/actuator_semi_active.yaml: the LPV request clipped on the damper's map, the
# semi-active LPV, continuous Skyhook (J_v 14.60 against two-state's 19.59 in
# config/controllers/semi_active.yaml) and SH-ADD. Each run on the -4 cm step, the 5 cm bump
# and ISO 8608 class C; each run recorded to MCAP, then each scenario's runs analysed: the
# semi-active runs' every force checked dissipative and inside damper_file's map, the energy
# per km at the scenario's road speed (the step has none). Bags, logs and report of a
# scenario go to <output_dir>/<scenario label>/. Paths as in config/demo/bump_comparison.yaml.
demo:
  output_dir: out/demo_semi_active
  backend: mujoco
  pacing: lockstep
  scenarios:
    - label: step
      scenario_file: config/scenarios/step_reference.yaml   # -4 cm at t = 5 s, 10 s
    - label: bump
      scenario_file: config/scenarios/bump.yaml             # 5 cm, 1 m long, at 10 m/s, at t = 1 s
      duration_s: 3.0       # 1.9 s after the bump (the scenario's 4 s: longer than the demo's 3 minutes allow)
    - label: iso8608_c
      scenario_file: config/scenarios/iso8608_class_c.yaml  # 20 m/s
      duration_s: 4.0       # 1 s fade-in, then 3 s (60 m) of class C
  # The damper map of actuator_semi_active.yaml's damper_file: the analysis checks the semi-active
  # runs' forces against it (analyze --damper-file).
  damper_file: config/vehicle/semi_active_damper.yaml
  plant:
    package: quarter_car_sim
    executable: plant_node
    params_file: config/nodes/plant/plant_mujoco.yaml
    wait_for_subscribers: 2       # controller and recorder
    overrides:
      recorder_window_steps: 500
  recorder:
    package: suspension_control
    executable: recorder
    params_file: config/nodes/recording/recorder.yaml
    overrides:
      stop_after_idle_s: 2.0
  parameter_names:
    plant_scenario: scenario_file
    plant_backend: backend
    plant_pacing: pacing
    plant_wait_for_subscribers: wait_for_subscribers
    controller_pacing: mode
    recorder_output: output_path
  runs:
    - label: passive                # the ideal actuator as the passive damper c = 1500 N s/m
      controller_params: config/nodes/controller/passive.yaml
    - label: lpv                    # the ideal actuator: 3000 N, no lag, its power not modelled
      controller_params: config/nodes/controller/lpv.yaml
    - label: lpv_20hz               # the same controller through a 20 Hz first-order actuator, efficiency 0.7
      controller_params: config/nodes/controller/lpv.yaml
      plant_overrides:
        actuator_file: config/vehicle/actuator_active_20hz.yaml
    - label: semi_clipped_lpv       # the LPV's request projected on the damper's map
      controller:
        package: suspension_control
        executable: controller_node
        params_file: config/nodes/controller/semi_clipped.yaml
        pacing_parameter: mode
        overrides:                  # the LPV file and its schedule (config/nodes/controller/lpv.yaml)
          controller_file: config/controllers/lpv.yaml
          rho_min: 0.0
          rho_max: 1.0
          schedule_comfort_fraction: 0.65
          schedule_limit_fraction: 0.75
          schedule_lead_time_s: 0.03
          rho_attack_time_constant_s: 0.0
          rho_release_time_constant_s: 0.2
      plant_overrides:
        actuator_file: config/vehicle/actuator_semi_active.yaml
    - label: semi_lpv               # the LPV scheduled on the damper's saturation
      controller_params: config/nodes/controller/semi_lpv.yaml
      plant_overrides:
        actuator_file: config/vehicle/actuator_semi_active.yaml
    - label: semi_skyhook_continuous
      controller_params: config/nodes/controller/semi_skyhook_continuous.yaml
      plant_overrides:
        actuator_file: config/vehicle/actuator_semi_active.yaml
    - label: semi_sh_add
      controller_params: config/nodes/controller/semi_sh_add.yaml
      plant_overrides:
        actuator_file: config/vehicle/actuator_semi_active.yaml
  controller_files:
    config/controllers/lpv.yaml: config/design/lpv.yaml
    config/controllers/semi_lpv.yaml: config/design/semi_lpv.yaml
