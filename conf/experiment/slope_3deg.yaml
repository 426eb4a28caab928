# @package _global_
# The paper's slope experiment: the half-step on ground inclined γ1 = 3°, γ2 = 2° (unknown to
# the nominal gait), from the paper's Δq.
defaults:
  - override /gait: halfstep
  - override /contact: footpad
  - override /controller: tracking
  - override /terrain: slope
name: slope_3deg
duration: 0.0
disturbance:
  dq0_paper: [0, 0, 0, 0.051, 0, -0.023, 0.034, 0, -0.02, 0, 0, 0, 0, 0, 0, 0]
