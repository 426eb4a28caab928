# @package _global_
# GARIC learning on the biped (issue 12, the single-support probe): the single support of the
# slope half-step (γ1 = 3°, γ2 = 2°, the paper's Δq; 0.55 s, before the nominal weight
# transfer) repeated as episodes, from an all-zero rule base; the weights persist across
# episodes (learning.csv, policy.pt). Settings, and why (measured, issue 12):
# - a learner tick every control step: the biped's ZMP answers an ankle torque the right way
#   from the first millisecond (the toy's first went the wrong way), and exploration held for
#   25 ms already throws the ZMP to the sole edge, so TD steps of 1 ms;
# - sigma_scale 5 N·m (20 gave 88 mm), input_scale 10 N·m (200 learns far slower);
# - the graded reinforcement (the paper's binary R is 0 below its 20 mm limit, so nothing
#   pushes the error lower once it is under it): balance.reinforcement=binary to compare.
defaults:
  - override /gait: halfstep
  - override /contact: footpad
  - override /controller: tracking_rl
  - override /terrain: slope
name: slope_ssp_learn
duration: 0.55
episodes: 40
disturbance:
  dq0_paper: [0, 0, 0, 0.051, 0, -0.023, 0.034, 0, -0.02, 0, 0, 0, 0, 0, 0, 0]
balance:
  reinforcement: graded
controller:
  compensator:
    garic:
      rule_base: zero
      update_every: 1
      sigma_scale: 5.0
      input_scale: 10.0
