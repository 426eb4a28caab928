# The paper's full hybrid controller of Fig. 4: P1 + the GARIC learner P2 + K·P3 (impact).
defaults:
  - tracking_rl
  - _self_
name: hybrid
impact: true
qref: true
stabilizer:
  # the pelvis lowered for the ground the latched feet measure (bipedrl/control/qref/reach.py):
  # robust_slopes 86 -> 104 of 105 (every +5° and (3°, ±3°) walk but (5°, -3°) seed 2; none
  # lost), slope_walk 29.4 / 19.8 -> 25.5 / 18.3 mm, flat ground unchanged to the bit;
  # 0.98: 103 (the (-5°, 3°) seeds 0, 1 fell), 0.99: (3°, 3°) seed 0 fell at 12.27 s
  reach_ratio: 0.985
