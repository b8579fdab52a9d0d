"""Disturbance-polygon sweeps: bisection on the push impulse per direction, simulator
backends, the trial runner with its CSV cache, and the polar plots (paper Sec. VI-B)."""
