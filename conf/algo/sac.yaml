# SAC (stable-baselines3) for `bipedrl train algo=sac` (bipedrl/rl_settings.py).
name: sac
learning_rate: 3.0e-4
batch_size: 256
gamma: 0.99
buffer_size: 100000
learning_starts: 1000
