# @package _global_
# Training a residual policy on the slope walk (issue 28, `bipedrl train experiment=train_residual
# algo=ppo seed=0 total_steps=200000`): the 10-step walk under hybrid, each episode on ground,
# model and sensors drawn from the ranges below (bipedrl/rl_settings.py); evaluation
# (learning.csv) on its own fixed draws. Under `bipedrl run` it is the slope walk itself.
defaults:
  - override /gait: walk
  - override /contact: footpad
  - override /controller: hybrid
  - override /terrain: slope
  - override /algo: ppo
name: train_residual
duration: 0.0
gait:
  t_stand: 1.6
recording:
  mcap: false
env:
  conditions:
    slope_x_deg: [-3.0, 3.0]
    slope_y_deg: [-2.0, 2.0]
    push_impulse: [0.0, 10.0]
    push_steps: [1, 8]
    model_mass_scale: [0.9, 1.1]
    sensor_noise: [0.0, 2.0]
train:
  total_steps: 200000
  eval_every: 10000
  eval_episodes: 2
  checkpoint_every: 50000
