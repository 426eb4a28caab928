# @package _global_
# Online learning within one walk, as Fig. 12 (issue 12): a 20-step walk on the paper's slope
# (γ1 = 3°, γ2 = 2°) under the full hybrid controller from an all-zero rule base, one episode;
# the learner ticks every control step through every step of the walk (learning_steps.csv:
# one row per step; fig12_internal_reinforcement.png: R̂ through the walk with the touch-downs
# marked). Learner settings as slope_learn.
defaults:
  - override /gait: walk
  - override /contact: footpad
  - override /controller: hybrid
  - override /terrain: slope
name: slope_walk_learn
duration: 0.0
gait:
  t_stand: 1.6
  n_steps: 20
balance:
  reinforcement: graded
controller:
  # the footholds q_ref keeps its own ankle CoP loop beside P2 (P2's ankle torques add to it as
  # ankle-reference rates): from zero rules P2 gives nothing, and without the loop the walk
  # falls in its first single support (measured: 10 of 10 episodes fell)
  stabilizer:
    cop_with_p2: true
  compensator:
    garic:
      rule_base: zero
      update_every: 1
      sigma_scale: 5.0
      input_scale: 10.0
