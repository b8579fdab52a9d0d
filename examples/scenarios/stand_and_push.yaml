# Stand TOCABI on flat ground in the walking-ready pose and push its pelvis from the front.
# Units: SI (m, s, N, rad) unless a field name says otherwise (deg). See diagrams/scenario.py.
name: stand_and_push
plant_config:                  # Drake MultibodyPlantConfig
  time_step: 0.0005            # [s] plant step: the joint PD runs at 2 kHz
  discrete_contact_approximation: sap   # SAP integrates the PD actuators implicitly
simulator_config:              # Drake SimulatorConfig
  target_realtime_rate: 0.0           # 0 = as fast as possible
duration: 4.0                # [s]
initial_pose:
  feet_midpoint_xy: [0.0, 0.0] # [m]
  yaw_deg: 0.0                 # [deg]
  arms: front                  # arms down beside the torso
joint_pd:
  gravity_compensation: contact  # contact-consistent gravity torques (see systems/joint_pd.py)
pushes:
  # 75 N for 0.2 s = 15 N s, theta = 270 deg: from the front, towards -x (paper convention).
  - magnitude: 75.0            # [N]
    direction_deg: 270.0       # [deg]
    duration: 0.2              # [s]
    start_time: 1.0            # [s]
fall_detection:
  min_pelvis_height: 0.55      # [m]
  max_tilt_deg: 40.0           # [deg]
visualization:                 # Drake VisualizationConfig
  publish_period: 0.03125      # [s] 32 frames per second
recording:
  enabled: true
  markers: true                # CoM ground projection (red) and push arrow (orange)
output_dir: out
