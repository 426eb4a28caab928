# @package _global_
# GARIC learning over episodes of the slope walk (issue 12): the 10-step walk of slope_walk
# (γ1 = 3°, γ2 = 2°, unknown to the nominal gait) under the full hybrid controller, from an
# all-zero rule base, repeated as episodes; the weights persist across episodes
# (learning.csv, learning_steps.csv, policy.pt). The learner settings are those measured to
# learn in single support (slope_ssp_learn: a TD tick every control step, σ scale 5 N·m,
# input scale 10 N·m, the graded reinforcement). Each episode ends where the walk ends: at a
# fall (the TD chain is closed there) or after the last step.
defaults:
  - override /gait: walk
  - override /contact: footpad
  - override /controller: hybrid
  - override /terrain: slope
name: slope_learn
duration: 0.0
episodes: 20
gait:
  t_stand: 1.6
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
