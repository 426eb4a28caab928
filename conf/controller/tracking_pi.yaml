# Baseline: P1 + a conventional PI compensator of ΔM (the paper's ref. [27]).
defaults:
  - tracking
  - _self_
name: tracking_pi
compensator:
  kind: pi
