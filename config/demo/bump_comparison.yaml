# The main job (`make demo`): the reference scenario on the MuJoCo multi-body plant for
# each strategy (passive, LTI comfort, LTI road holding, LPV, Skyhook), in lockstep,
# each run recorded to MCAP, then all runs analysed.
# Input files are found as every configuration file's are (suspension_core.paths: this
# file's folder, the current folder, then the repository root); outputs (output_dir,
# controller_files) are relative to the repository root. Command-line options of
# `ros2 run suspension_control demo` override scenario, plant backend and pacing.
demo:
  output_dir: out/demo
  scenario_file: config/scenarios/step_reference.yaml
  backend: mujoco                 # or two_dof
  pacing: lockstep                # or realtime
  plant:
    package: quarter_car_sim
    executable: plant_node
    params_file: config/nodes/plant/plant_mujoco.yaml
    wait_for_subscribers: 2       # controller and recorder
    overrides:
      recorder_window_steps: 500  # lockstep: never more than 500 steps ahead of the bag (no sample lost)
  recorder:
    package: suspension_control
    executable: recorder
    params_file: config/nodes/recording/recorder.yaml
    overrides:
      stop_after_idle_s: 2.0      # the recorder closes its bag once the run has ended
  # Node parameter names the demo sets on top of the params files.
  parameter_names:
    plant_scenario: scenario_file
    plant_backend: backend
    plant_pacing: pacing
    plant_wait_for_subscribers: wait_for_subscribers
    controller_pacing: mode
    recorder_output: output_path
  runs:
    - label: passive
      controller_params: config/nodes/controller/passive.yaml
    - label: lti_comfort
      controller_params: config/nodes/controller/lti_comfort.yaml
    - label: lti_roadholding
      controller_params: config/nodes/controller/lti_roadholding.yaml
    - label: lpv
      controller_params: config/nodes/controller/lpv.yaml
    - label: skyhook              # the comfort-tuned Skyhook (config/controllers/skyhook.yaml, shipped)
      controller_params: config/nodes/controller/skyhook.yaml
  # Vertex-controller files the runs need: synthesized from these designs if missing.
  controller_files:
    config/controllers/lti_comfort.yaml: config/design/lti_comfort.yaml
    config/controllers/lti_roadholding.yaml: config/design/lti_roadholding.yaml
    config/controllers/lpv.yaml: config/design/lpv.yaml
