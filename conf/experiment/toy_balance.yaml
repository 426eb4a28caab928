# @package _global_
# The reduced balance plant of issue 6: one foot on the elastic pad carrying the upper body
# of Table 1 as an inverted pendulum on a 2-DOF ankle, on a slope. Episodes repeat with the
# compensator's learning kept. The experiment exists to show learning, so its default is the
# GARIC learner from an all-zero rule base (controller=tracking_rl, rule_base=zero); compare
# with controller=tracking|tracking_pi, or controller.compensator.garic.rule_base=expert.
# Choices (measured, see issue 6's note and bipedrl/experiment/toy.py):
# - 3°/1°: at 2° lateral the toy's ZMP sits 46 mm of the 60 mm half-width off centre and any
#   exploration along y tipped it;
# - zmp_error_limit 0.04 m ≈ 77 % of tracking-only's error;
# - 4 s episodes: the ZMP answers an ankle torque the wrong way for ~25 ms and the right way
#   after ~0.3 s; every episode starts from the flat-ground posture, so its first ~0.25 s
#   carry ~72 mm of error whatever the compensator, a floor that dominates 2 s episodes;
# - learner ticks of 1 s (update_every 1000) for the same reason, λ 0.9 so a tick's
#   exploration is also credited for the next interval; input_scale 200 N·m keeps the rule
#   output's slope (a feedback gain) gentle; the critic sees |ZMP error| per axis.
defaults:
  - override /contact: footpad
  - override /controller: tracking_rl
name: toy_balance
plant: toy
episodes: 50
duration: 4.0
terrain:
  slope_x_deg: 3.0
  slope_y_deg: 1.0
balance:
  zmp_error_limit: 0.04
  reinforcement: graded
controller:
  compensator:
    distribution: ankle
    garic:
      rule_base: zero
      torque_scale: 100.0
      input_scale: 200.0
      sigma_scale: 20.0
      update_every: 1000
      lam: 0.9
      lr_actor: 0.2
      lr_critic: 0.1
      lr_antecedent: 0.0
      error_scale: [0.04, 0.04]
    pi:
      kp: 0.3
      ki: 5.0
      p_max: 200.0
