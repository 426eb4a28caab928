# @package _global_
# Model error and sensor noise (issue 13): flat_walk's 10-step walk on flat ground with the
# controller's model of one link group 20 % light or heavy (robot.model_error, masses only; the
# plant keeps Table 1) and Gaussian noise of σ = 0 or 5 N on each of the 8 sole sensors, with
# P1's model-error observer off and on (controller.observer_tau = 0 / 0.05 s).
# One group at a time: 7 model cells (exact, trunk / legs / arms × 0.8, 1.2) × 2 noise levels
# × 2 observer settings = 28 walks per controller.
# `bipedrl run -m experiment=robust_model controller=tracking,hybrid` runs them (add
# seed=0,1,2 for intervals over seeds, hydra/launcher=joblib to use the cores);
# `bipedrl report` on the sweep folder tabulates survival, fall time and the ZMP error per
# controller and cell (bipedrl/report/robustness.py).
defaults:
  - override /gait: walk
  - override /contact: footpad
  - override /controller: tracking
name: robust_model
duration: 0.0
hydra:
  sweeper:
    params:
      robot.model_error: "{},{trunk:{mass:0.8}},{trunk:{mass:1.2}},{legs:{mass:0.8}},\
        {legs:{mass:1.2}},{arms:{mass:0.8}},{arms:{mass:1.2}}"
      contact.sensor_noise: 0,5
      controller.observer_tau: 0,0.05
