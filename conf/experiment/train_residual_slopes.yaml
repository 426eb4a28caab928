# @package _global_
# Training a residual policy for the slope walk's ZMP error (issue 28 (b)): the 10-step walk under
# hybrid on ground drawn per episode (γ1 ∈ [−4, 4]°, γ2 ∈ [−3, 3]°), no push, no model error,
# the slopes within 1° of slope_walk's (3°, 2°) held out (drawn again), so that slope_walk is
# an evaluation on ground never trained on. The reward is the squared ZMP error against the
# nominal (metrics.csv's zmp_err, the measure of (b)) with a clip far above hybrid's errors
# (95 mm: the hand-over peaks of double support are ≈ 80 mm and they are 46 % of slope_walk's
# squared x error; train_residual's 63 mm clip cut them off). Under `bipedrl run` it is the
# slope walk itself.
defaults:
  - override /gait: walk
  - override /contact: footpad
  - override /controller: hybrid
  - override /terrain: slope
  - override /algo: ppo
name: train_residual_slopes
duration: 0.0
gait:
  t_stand: 1.6
recording:
  mcap: false
env:
  conditions:
    slope_x_deg: [-4.0, 4.0]
    slope_y_deg: [-3.0, 3.0]
    slope_holdout_deg: [3.0, 2.0, 1.0]
  reward:
    alive: 1.0
    w_zmp: 0.25
    zmp_scale: 0.05
    zmp_clip: 3.6
    w_action: 0.05
train:
  total_steps: 150000
  eval_every: 15000
  eval_episodes: 4
  checkpoint_every: 25000
