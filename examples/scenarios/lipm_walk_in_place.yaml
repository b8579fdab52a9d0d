# 14 steps in place on the LIPM (paper Sec. VI-B): 0.6 s SSP + 0.3 s DSP, no push.
gait:
  n_steps: 14
  t_ssp: 0.6
  t_dsp: 0.3
lipm:
  mass: 95.6
  com_height: 0.886  # walking-ready pose, FK of the model
