# @package _global_
# Payloads on the trunk (issue 27, item 3): flat_walk's 10 steps with 10 or 15 kg added to the
# plant's upper trunk (disturbance.payload_kg, unknown to the controller's model) and Gaussian
# noise of σ = 5 N on each of the 8 sole sensors, seeds 0-2: 6 walks per controller.
# `bipedrl run -m experiment=robust_payload controller=hybrid`; `bipedrl report` on the sweep
# folder lists each walk. The link groups' model error of the same item: `robust_model`.
defaults:
  - override /gait: walk
  - override /contact: footpad
  - override /controller: hybrid
name: robust_payload
duration: 0.0
contact:
  sensor_noise: 5.0
hydra:
  sweeper:
    params:
      disturbance.payload_kg: 10,15
      seed: 0,1,2
