# @package _global_
# Robustness over slopes (issue 13): the 10-step walk on ground inclined by γ1 × γ2, three
# seeds per cell. `bipedrl run -m experiment=robust_slopes controller=tracking,hybrid` runs the
# grid (7 × 5 × 3 = 105 walks per controller; add hydra/launcher=joblib); `bipedrl report` on
# the sweep folder draws the survival and ZMP-error maps (bipedrl/report/robustness.py).
defaults:
  - override /gait: walk
  - override /contact: footpad
  - override /controller: tracking
name: robust_slopes
duration: 0.0
terrain:
  start: upright  # standing upright on the slope at t = 0, as slope_walk
hydra:
  sweeper:
    params:
      terrain.slope_x_deg: -5,-3,-1,0,1,3,5
      terrain.slope_y_deg: -3,-2,0,2,3
      seed: 0,1,2
