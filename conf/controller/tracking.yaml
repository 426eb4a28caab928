# P1 only: computed torque, eq. 3 (stable sign), floating base with the measured sole forces.
name: tracking
tracking: computed_torque
gains:
  legs: {omega_n: 20.0, zeta: 1.0}
  waist: {omega_n: 20.0, zeta: 1.0}
  arms: {omega_n: 20.0, zeta: 1.0}
compensator:
  kind: none
