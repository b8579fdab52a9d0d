# Walk in place with comparison method 3 (instantaneous CP feedback [15] + stepping [24]) at
# a CP-feedback gain K = 2.0 on both axes instead of the published 1.4 / 1.3 (the default,
# kept by the tuning rule: docs/decisions.md "One tuning rule"): the CP error decays at
# k = w (K - 1) = 3.3 1/s. Not used by any figure of the comparison:
#   python examples/walk_in_place.py --scenario examples/scenarios/walk_in_place_cp_feedback_k2.yaml \
#       --method cp_feedback_khadiv
# Units: SI (m, s, N, rad) unless a field name says otherwise (deg).
name: walk_in_place_k2           # outputs walk_in_place_k2_<method>.html, .png, .npz
method: !CpFeedbackKhadiv {}     # method 3: CP feedback [15] + stepping [24]
cp_feedback:
  gain_x: 2.0                  # [-] K_x (default: the published 1.4)
  gain_y: 2.0                  # [-] K_y (default: the published 1.3)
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
