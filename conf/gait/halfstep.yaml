# The paper's half-step (Sect. 5): l = 0.40 m in T = 0.75 s, single support, heel strike and
# the first part of double support, cut from a steady walk (bipedrl/gait/nominal.py).
kind: halfstep
step_length: 0.40
step_period: 0.75
ds_fraction: 0.2
com_height: 1.07
clearance: 0.05
landing_velocity: 0.0
preview_horizon: 1.6
arms: still
