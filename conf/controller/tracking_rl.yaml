# The paper's hybrid controller without impact control: P1 + the GARIC learner (Sect. 4.2).
defaults:
  - tracking
  - _self_
name: tracking_rl
compensator:
  kind: garic
  garic:
    rule_base: expert
