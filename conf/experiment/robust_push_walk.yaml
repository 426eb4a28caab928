# @package _global_
# Pushes on the walk (issue 13, item 2): flat_walk's 10 steps, an impulse at the trunk (0.3 m
# above its frame, spread over 50 ms) at a phase of step 3 (0-based: the 4th footstep's
# swing), sagittal or lateral. `bipedrl run -m experiment=robust_push_walk
# controller=hybrid hydra/launcher=joblib`; `bipedrl report` on the sweep folder tabulates the
# largest impulse survived (no fall through the walk) per phase and direction. A grid, not a
# bisection (Hydra's basic sweeper has none); refine it where the table says.
defaults:
  - override /gait: walk
  - override /contact: footpad
  - override /controller: hybrid
name: robust_push_walk
duration: 0.0
disturbance:
  test_push:
    step: 3
hydra:
  sweeper:
    params:
      disturbance.test_push.impulse: 5,10,20,30
      disturbance.test_push.phase: 0,0.25,0.5,0.75
      disturbance.test_push.direction: sagittal,lateral
