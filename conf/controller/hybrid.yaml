# The paper's full hybrid controller of Fig. 4: P1 + the GARIC learner P2 + K·P3 (impact).
defaults:
  - tracking_rl
  - _self_
name: hybrid
impact: true
qref: true
stabilizer:
  # the pelvis lowered for the ground the latched feet measure (bipedrl/control/qref/reach.py):
  # robust_slopes 86 -> 105 of 105, slope_walk 29.4 / 19.8 -> 25.1 / 16.8 mm, flat ground
  # unchanged to the bit; a narrow optimum: 0.98 stood 103 (the (-5°, 3°) seeds 0, 1 fell),
  # 0.985 104 ((5°, -3°) seed 2 fell at 8.81 s), 0.99 let (3°, 3°) seed 0 fall at 12.27 s
  reach_ratio: 0.9825
