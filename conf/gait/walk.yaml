# A walk of n_steps from standing to standing (start, steady steps of 0.40 m / 0.75 s, stop).
kind: walk
n_steps: 10
step_length: 0.40
step_period: 0.75
ds_fraction: 0.2
com_height: 1.07
clearance: 0.05
landing_velocity: 0.0
preview_horizon: 1.6
arms: still
