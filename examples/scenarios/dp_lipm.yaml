# LIPM walk in place for the disturbance-polygon sweep (examples/disturbance_polygon.py).
# One set of shared parameters for every method: the method only flips switches
# (sweeps/backends.py METHOD_SWITCHES); the sweep adds the push itself.
# Units: SI (m, s, N). Every other field keeps the default of its block (systems/*.py).
gait:
  n_steps: 14        # SSPs; SSP 1 is left support, the push is in SSP 5 (left support)
  t_ssp: 0.6         # [s] nominal SSP
  t_dsp: 0.3         # [s] nominal DSP (Fig. 4(b) cases override it)
lipm:
  mass: 95.6         # [kg]
  com_height: 0.89   # [m] CoM of the walking-ready pose above the sole
fall_cp_distance: 0.25   # [m] CP this far outside the support box = fall
