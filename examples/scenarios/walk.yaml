# TOCABI walks where it is told: 14 steps of 0.9 s (0.6 s SSP + 0.3 s DSP) at a target
# velocity (examples/walk.py sets it from --vx / --vy), no push. As walk_in_place.yaml, but the
# footholds stay on the world plan and the stance foot's yaw is measured (the two fields
# below; docs/decisions.md, "Walking where told").
# Units: SI (m, s, N, rad) unless a field name says otherwise (deg). Every block's parameters
# default to the values in its module (systems/*.py); see diagrams/walking_scenario.py.
name: walk
method: !ProposedDsp {}          # proposed method (eq. (7), 500:1:1000) with the DSP scaler (eq. (8))
plant_config:                  # Drake MultibodyPlantConfig
  time_step: 0.002             # [s] plant step = control period: joint PD and chain at 500 Hz
                               # (the paper's 2 kHz: 0.0005; docs/decisions.md#rates)
  discrete_contact_approximation: sap
simulator_config:              # Drake SimulatorConfig
  target_realtime_rate: 0.0           # 0 = as fast as possible
gait:
  n_steps: 14                  # SSPs; SSP 1 is left support (the right foot swings first)
  t_ssp: 0.6                   # [s]
  t_dsp: 0.3                   # [s]
  t_init: 2.12                 # [s] initial DSP (puts SSP 5 at 70 % left at 5.9 s)
  foot_y: 0.1225               # [m] feet at y = +-0.1225
  velocity_x: 0.0              # [m/s] forward (0.1111: 0.1 m per step)
  velocity_y: 0.0              # [m/s] to the left
pattern:
  rebase_footholds: false      # a moved landing leaves the later footholds on the plan
swing_foot:
  follow_measured_yaw: true    # the stance foot's yaw target is its measured yaw
mpc:
  w_step: 0.01                 # dF weight w_f (published ICRA value; see walking_scenario.py)
zmp_controller:
  ankle_angle_limit: 0.05      # [rad] clamp of the ankle admittance offsets (walking default)
com_trajectory:
  cp_pull_gain: 15.0           # [1/s] pull of the integrated CP to the measured CP
  com_pull_gain: 5.0           # [1/s] pull of the desired CoM to the measured CoM
velocity_feedforward: legs_swing_ankle  # IK v_des on all leg joints but the stance ankles
fall_detection:
  min_pelvis_height: 0.55      # [m]
  max_tilt_deg: 40.0           # [deg]
visualization:                 # Drake VisualizationConfig
  publish_period: 0.03125      # [s] 32 frames per second
recording:
  enabled: true
  markers: true                # CoM, measured CP, desired/measured ZMP, steps, push arrow
run_to_walk_end: true          # simulate to the end of the walk + stand_after_walk
stand_after_walk: 1.0          # [s]
log_period: 0.004              # [s] signal log (npz): a whole number of the control period
output_dir: out
