# MuJoCo >= 4 (bipedrl/sim/mujoco_plant.py): the same robot, pads, ground and controller on the
# second engine (issue 29). `bipedrl run experiment=slope_walk sim=mujoco`.
engine: mujoco
mujoco_timeconst: 0.02  # s, solref time constant of its own contacts (falls, contact=rigid)
