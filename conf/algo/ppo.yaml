# PPO (stable-baselines3), the first backend of `bipedrl train` (bipedrl/rl_settings.py).
# Smaller steps than SB3's defaults for a noisy return (one push per episode decides whether the
# walk stands): with 3e-4, 10 epochs of 64 over 1024 steps and γ 0.99 the clip fraction was
# 0.2-0.3 on train_residual's push episodes, with these 0.03-0.09 (approx. KL ≈ 0.008); the
# evaluation curve is flat with either (issue 28: a push walk's fall flips with a residual of
# 0.002 of the bounds, CHANGELOG).
name: ppo
learning_rate: 1.0e-4
n_steps: 2048
batch_size: 256
n_epochs: 5
gamma: 0.98
gae_lambda: 0.95
clip_range: 0.2
log_std_init: -2.5
