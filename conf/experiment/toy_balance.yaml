# @package _global_
# The reduced balance plant of issue 6: one foot on the elastic pad carrying the upper body
# of Table 1 as an inverted pendulum on a 2-DOF ankle, on a slope. Episodes repeat with the
# compensator's learning kept. Choose the compensator with controller=tracking|tracking_pi|
# tracking_rl (controller.compensator.rule_base=zero|expert).
# 3°/1°: at 2° lateral the toy's ZMP sits 46 mm of the 60 mm half-width off centre and any
# exploration along y tipped it. zmp_error_limit 0.04 m ≈ 77 % of tracking-only's error.
defaults:
  - override /contact: footpad
  - override /controller: tracking
name: toy_balance
plant: toy
episodes: 50
duration: 2.0
terrain:
  slope_x_deg: 3.0
  slope_y_deg: 1.0
balance:
  zmp_error_limit: 0.04
controller:
  compensator:
    distribution: ankle
    torque_scale: 100.0
    input_scale: 30.0
    sigma_scale: 40.0
    update_every: 200
    lr_actor: 1.0
    lr_critic: 0.1
    lr_antecedent: 0.0
    error_scale: [0.05, 0.2]
    pi_kp: 0.3
    pi_ki: 5.0
    pi_max: 200.0
