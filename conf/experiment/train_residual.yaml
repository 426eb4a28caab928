# @package _global_
# Training a residual policy on the slope walk (issue 28, `bipedrl train experiment=train_residual
# algo=ppo seed=0 total_steps=200000`): the 10-step walk under hybrid, each episode on ground,
# model and sensors drawn from the ranges below (bipedrl/rl_settings.py); evaluation
# (learning.csv) on its own fixed draws. Under `bipedrl run` it is the slope walk itself.
# The push: sagittal, 10-14 N·s, the band where hybrid falls and a residual on its inputs can
# stand (scripts/residual_probe.py --pushes: at 12 N·s hybrid falls at phases 0.25/0.5/0.75 of
# the 4th single support and a DCM feedback on the ankle pitches stands all three; at 20 N·s no
# residual tried stands). Up to 10 N·s hybrid never fell: no fall for a residual to prevent.
defaults:
  - override /gait: walk
  - override /contact: footpad
  - override /controller: hybrid
  - override /terrain: slope
  - override /algo: ppo
name: train_residual
duration: 0.0
terrain:
  start: upright  # standing upright on the slope at t = 0, as slope_walk
gait:
  t_stand: 1.6
recording:
  mcap: false
env:
  conditions:
    slope_x_deg: [-3.0, 3.0]
    slope_y_deg: [-2.0, 2.0]
    push_impulse: [10.0, 14.0]
    push_steps: [1, 8]
    push_directions: [sagittal]
    model_mass_scale: [0.9, 1.1]
    sensor_noise: [0.0, 2.0]
train:
  total_steps: 200000
  eval_every: 10000
  eval_episodes: 2
  checkpoint_every: 50000
