# The full hybrid controller (hybrid.yaml) with P1's model-error observer on: the residual of the
# model's equation of motion over the last step, low-passed with observer_tau, added to ĥ in
# eq. 3 (bipedrl/control/tracking.py). Beyond the paper (its eq. 3 has no observer, so `hybrid`
# keeps it off): the mix for a model that is wrong — a payload, a link group's mass off by 20 %
# (README, Results: the model-error and payload tables).
defaults:
  - hybrid
  - _self_
name: hybrid_observer
observer_tau: 0.05
