# The paper's elastic footpad (Fig. 1b, eq. 2), computed by bipedrl. Units: N/m, N·s/m², N·s/m, m.
kind: footpad
k: 1.5e5
lam: 2.0e5
d: 300.0
thickness: 0.02
k_t: 5.0e4
d_t: 200.0
mu: 0.8
