# bipedrl primary config. Groups: robot, contact, terrain, sim, gait, controller, algo
# (bipedrl train), experiment.
# Every key is typed by bipedrl/config.py (the `schema` entry): typos and wrong types fail at start.
defaults:
  - schema
  - robot: table1
  - contact: rigid
  - terrain: flat
  - sim: pybullet
  - gait: stand
  - controller: stand_pd
  - algo: ppo
  - _self_
  - experiment: stand

hydra:
  run:
    dir: runs/${name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: runs/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    name: bipedrl
    chdir: false
    config:
      override_dirname:
        exclude_keys: [experiment, hydra.launcher]
