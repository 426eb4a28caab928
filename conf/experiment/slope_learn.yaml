# @package _global_
# GARIC learning over episodes of the slope walk (issue 12): the 10-step walk of slope_walk
# (γ1 = 3°, γ2 = 2°, unknown to the nominal gait) under the full hybrid controller, from an
# all-zero rule base, repeated as episodes; the weights persist across episodes
# (learning.csv, learning_steps.csv, policy.pt). The learner settings: σ scale 5 N·m, input
# scale 10 N·m and the graded reinforcement as in single support (slope_ssp_learn), but ticks
# of 10 ms and lr_actor 0.01 (below). Each episode ends where the walk ends: at a
# fall (the TD chain is closed there) or after the last step.
defaults:
  - override /gait: walk
  - override /contact: footpad
  - override /controller: hybrid
  - override /terrain: slope
name: slope_learn
duration: 0.0
terrain:
  start: upright  # standing upright on the slope at t = 0, as slope_walk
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
    # the trailing foot lifts off below 50 N once its nominal swing has begun: with zero rules it
    # kept 30-50 N on its heel past its lift-off (above liftoff_force, 20 N), stayed held and
    # never swung, and the walk fell at 4.04 s; with it the frozen zero rules walk the 10 steps
    liftoff_swing: 50.0
  compensator:
    garic:
      rule_base: zero
      # ticks of 10 ms and a 5x smaller actor step (measured on slope_learn, 20 episodes, seed
      # 0): the one setting tried that learns on the walk (0 falls, 36.5 -> 32.5 mm), where
      # ticks of 1 ms (17 falls, 2.8x worse), 5 ms, lr_actor >= 0.02 or lambda 0.9 drift and
      # fall; P2 acts on the ZMP through the ankle references ~50 ms later, beyond the reach
      # of 1-ms ticks with gamma 0.9 (README, Learning on walks)
      update_every: 10
      lr_actor: 0.01
      sigma_scale: 5.0
      input_scale: 10.0
