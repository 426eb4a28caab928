# @package _global_
# Pushes (issue 13): the half-step on flat ground from the paper's Δq, an impulse at the trunk
# (0.3 m above its frame) at a phase of its step, sagittal or lateral. `bipedrl run -m
# experiment=robust_push controller=tracking,tracking_pi,hybrid` grids the impulse; `bipedrl
# report` on the sweep folder tabulates the largest impulse survived (no fall in 1.2 s) per
# phase and direction (bipedrl/report/robustness.py). A grid, not a bisection: Hydra's basic
# sweeper has none; refine the grid where the table says.
defaults:
  - override /gait: halfstep
  - override /contact: footpad
  - override /controller: tracking
name: robust_push
duration: 1.2
disturbance:
  dq0_paper: [0, 0, 0, 0.051, 0, -0.023, 0.034, 0, -0.02, 0, 0, 0, 0, 0, 0, 0]
hydra:
  sweeper:
    params:
      disturbance.test_push.impulse: 0,5,10,20,40
      disturbance.test_push.phase: 0.25,0.5,0.75
      disturbance.test_push.direction: sagittal,lateral
