# PPO (stable-baselines3), the first backend of `bipedrl train` (bipedrl/rl_settings.py).
name: ppo
learning_rate: 3.0e-4
n_steps: 1024
batch_size: 64
n_epochs: 10
gamma: 0.99
gae_lambda: 0.95
clip_range: 0.2
log_std_init: -2.0
