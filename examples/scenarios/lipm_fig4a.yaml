# Paper Fig. 4(a): the same push at 30 % of the swing left (SSP 5, left support), WITH the
# DSP scaler (the example also runs it with dsp_scaler.enabled = false).
gait:
  n_steps: 14
lipm:
  mass: 95.6
  com_height: 0.886  # walking-ready pose, FK of the model
dsp_scaler:
  enabled: true
pushes:
  - magnitude: 225.0
    direction_deg: 270.0
    duration: 0.2
    ssp_index: 5
    fraction_left: 0.3
