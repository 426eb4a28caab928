# The paper's Table 1 (78.66 kg as printed; two inertia tensors fixed minimally, see bipedrl/robot/params.py).
name: table1
model_mass_scale: 1.0
model_inertia_scale: 1.0
