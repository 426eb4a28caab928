# @package _global_
# The paper's half-step on flat ground from the paper's initial deviation Δq (Sect. 5).
defaults:
  - override /gait: halfstep
  - override /contact: footpad
  - override /controller: tracking
name: flat_halfstep
duration: 0.0
disturbance:
  dq0_paper: [0, 0, 0, 0.051, 0, -0.023, 0.034, 0, -0.02, 0, 0, 0, 0, 0, 0, 0]
