# @package _global_
# Online learning within one walk, as Fig. 12 (issue 12): a 20-step walk on the paper's slope
# (γ1 = 3°, γ2 = 2°) under the full hybrid controller from an all-zero rule base, one episode;
# the learner ticks every 10 control steps through every step of the walk (learning_steps.csv:
# one row per step; fig12_internal_reinforcement.png: R̂ through the walk with the touch-downs
# marked). Everything else (the stabilizer and learner settings) is slope_learn's.
defaults:
  - slope_learn
  - _self_
name: slope_walk_learn
episodes: 1
gait:
  n_steps: 20
