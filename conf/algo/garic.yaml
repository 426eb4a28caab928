# GARIC, the paper's P2 learner (Sect. 4.2), trained over the same env episodes as a residual
# policy: the residual's action held at zero (`hybrid` itself), P2's learner kept from episode
# to episode, evaluated frozen on the same fixed draws (bipedrl/learn/train.py, train_garic).
# `bipedrl train experiment=train_residual algo=garic seed=0`; the network settings of
# AlgoConfig are not used.
name: garic
