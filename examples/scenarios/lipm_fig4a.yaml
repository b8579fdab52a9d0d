# Paper Fig. 4(a): the same push at 30 % of the swing left (SSP 5, left support), WITH the
# DSP scaler (the example also runs it without: method Proposed).
method: !ProposedDsp {}          # proposed method (eq. (7), 500:1:1000) with the DSP scaler (eq. (8))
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
    fraction_left: 0.3
