# A walk of n_steps from standing to standing (start, steady steps of 0.40 m / 0.75 s, stop).
kind: walk
n_steps: 10
step_length: 0.40
step_period: 0.75
ds_fraction: 0.2
com_height: 1.07
clearance: 0.05
# 0.05 m/s at touch-down: with a zero-velocity landing the plan covers its last 2 mm in
# ≈ 45 ms, so a 2 mm error of the aim is a 30-45 ms early or late landing; the hybrid walk
# then stood on 19 of 45 slope cells x seeds, 30 with 0.05 m/s (and the swing-leg correction) (0.1: 10 of 15 cells of seed 0,
# 0.15: 3, 0.2: 1 — the strike grows; README, Results).
landing_velocity: 0.05
preview_horizon: 1.6
arms: still
