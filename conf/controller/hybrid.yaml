# The paper's full hybrid controller of Fig. 4: P1 + the GARIC learner P2 + K·P3 (impact).
defaults:
  - tracking_rl
  - _self_
name: hybrid
impact: true
qref: true
# P1's model-error observer (bipedrl/control/tracking.py; beyond the paper, whose eq. 3 has
# none): with the legs' yield below, the 10-step flat walk with 5 N of sensor noise stands every
# link group 20 % light and heavy (18 of 18 walks, seeds 0-2; 18 without the observer) and the
# 10 / 15 kg payloads (6 of 6; 5 without), 12 of the 16 pushes of robust_push_signs (12), and
# robust_slopes 105 of 105 (105); without the yield it kept the model errors (17 of 18) but
# lost the pushes (2 of 16 against 5)
observer_tau: 0.05
stabilizer:
  # the pelvis lowered for the ground the latched feet measure (bipedrl/control/qref/reach.py):
  # robust_slopes 86 -> 105 of 105, slope_walk 29.4 / 19.8 -> 25.1 / 16.8 mm, flat ground
  # unchanged to the bit; a narrow optimum: 0.98 stood 103 (the (-5°, 3°) seeds 0, 1 fell),
  # 0.985 104 ((5°, -3°) seed 2 fell at 8.81 s), 0.99 let (3°, 3°) seed 0 fall at 12.27 s
  reach_ratio: 0.9825
  # each leg yields to its sole's force beyond the plan's share (bipedrl/control/qref/compliance.py):
  # flat_walk 12.6 / 7.7 -> 5.6 / 2.3 mm, slope_walk 16.2 / 11.2 -> 8.1 / 3.6 mm, the landing
  # strike 291 -> 119 N (flat); c = 2000: 5.2 / 2.3 and 8.4 / 3.7 mm with a bouncing closing step,
  # 3000: 6.2 / 2.5 and 8.4 / 3.8, 4000: 9.3 / 4.0 and 12.2 / 4.7 mm
  leg_damper: 2500.0
  # the capture step (bipedrl/control/qref/targets.py, capture_shift): the swing foot's landing
  # moved by the DCM error beyond the ankle's reach; with it the 16 pushes of issue 27 item 4
  # stand 14 (12 without), model errors 18 / 18, payloads 6 / 6, robust_slopes 105 / 105, and
  # the 2 cm block under the 4th step stands (the pit still falls)
  capture:
    "on": true  # (quoted: YAML reads a bare on as a boolean)
