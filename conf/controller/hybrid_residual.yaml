# hybrid + a trained residual policy on q_ref (issue 28, bipedrl/control/residual.py): offsets of
# the desired ZMP p_d and of the ankle references, evaluated in numpy at 50 Hz. The policy:
# controller.residual.load=<file.zip from `bipedrl train`> or the name of one in
# bipedrl/policies/ (the default below).
defaults:
  - hybrid
  - _self_
name: hybrid_residual
residual:
  load: residual_ppo
