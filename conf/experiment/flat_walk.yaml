# @package _global_
# Ten steps from standing to standing on flat ground.
defaults:
  - override /gait: walk
  - override /contact: footpad
  - override /controller: tracking
name: flat_walk
duration: 0.0
