# The paper's full hybrid controller of Fig. 4: P1 + the GARIC learner P2 + K·P3 (impact).
defaults:
  - tracking_rl
  - _self_
name: hybrid
impact: true
qref: true
