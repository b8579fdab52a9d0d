# Paper Fig. 3(a): proposed CP-MPC + stepping controller WITHOUT the DSP scaler;
# 225 N in -x (theta = 270 deg) for 0.2 s, SSP 5 (left support), 70 % of the swing left (5.9 s).
method: !Proposed {}             # proposed method (eq. (7), 500:1:1000), DSP scaler off
gait:
  n_steps: 14
lipm:
  mass: 95.6
  com_height: 0.886  # walking-ready pose, FK of the model
pushes:
  - magnitude: 225.0
    direction_deg: 270.0
    duration: 0.2
    ssp_index: 5
    fraction_left: 0.7
