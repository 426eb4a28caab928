# @package _global_
# Ten steps from standing to standing on the paper's slope (γ1 = 3°, γ2 = 2°, unknown to the
# nominal gait). The standing time before the first step is one preview horizon (the least
# the preview needs), not the walk's default two.
defaults:
  - override /gait: walk
  - override /contact: footpad
  - override /controller: tracking
  - override /terrain: slope
name: slope_walk
duration: 0.0
# standing upright on the slope at t = 0 (q_ref's own reference), not perpendicular to it
terrain:
  start: upright
gait:
  t_stand: 1.6
