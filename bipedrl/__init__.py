"""bipedrl: hybrid model-based + reinforcement-learning balance control of a biped.

A reproduction of Katić, Rodić and Vukobratović, "Hybrid Dynamic Control Algorithm
for Humanoid Robots Based on Reinforcement Learning", J. Intell. Robot. Syst. (2007).
"""

__version__ = "0.1.0"
