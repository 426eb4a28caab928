# The paper's elastic footpad (Fig. 1b, eq. 2), computed by bipedrl (bipedrl/sim/footpad.py,
# where each value is justified). Per corner unit; units N/m, N·s/m², N·s/m, s, m.
kind: footpad
k: 1.25e5
lam: 5.0e4
c0: 100.0
k_m: 1.2e5
tau_m: 0.05
thickness: 0.02
k_t: 5.0e4
d_t: 100.0
mu: 0.8
