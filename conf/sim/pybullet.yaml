# PyBullet 3.2.7 (bipedrl/sim/biped.py): the default engine of every result so far.
engine: pybullet
