# The full hybrid controller (hybrid.yaml) with P1's model-error observer on the weight only
# (hybrid has it on every row):
# the residual of the model's equation of motion on the base's vertical row, low-passed with
# observer_tau, added to ĥ in eq. 3 (bipedrl/control/tracking.py, observer_rows). A mass error
# shows first as a weight the model misses (the trunk 20 % heavy: −86 N there), a push on the
# trunk as a horizontal force and moments that this row does not see: the mix that takes a
# model error and keeps the pushes of `hybrid` (README, Results: pushes, model error). Beyond
# the paper (its eq. 3 has no observer).
defaults:
  - hybrid
  - _self_
name: hybrid_weight
observer_tau: 0.05
observer_rows: weight
