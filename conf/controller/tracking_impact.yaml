# P1 + P3: computed torque (eq. 3) and the impact-force PI at the landing foot (eq. 11–14).
defaults:
  - tracking
  - _self_
name: tracking_impact
impact: true
