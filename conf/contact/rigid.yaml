# PyBullet's own contact on four spheres at the sole corners; sensors from the contact forces.
kind: rigid
mu: 0.8
