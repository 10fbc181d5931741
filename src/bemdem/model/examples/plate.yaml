# The paper's compression plate (a x 2a, a = 0.5 m) as one finite BEM region
name: plate
description: >
  Malinowski et al., section 5, solved by boundary elements alone: an a x 2a plate,
  E = 100 GPa, nu = 0, a uniform pressure of 0.05 GPa on top, the base fixed. The exact
  solution is uniaxial: u_y = -p y / E, sigma_yy = -p.
plane: strain
materials:
  rock: {E: 1.0e11, nu: 0.0, density: 2700.0}
subdomains:
  plate:
    type: bem
    region: finite
    material: rock
    boundary:
      - polygon: [[0.0, 0.0], [0.5, 0.0], [0.5, 1.0], [0.0, 1.0]]
        names: [base, right, top, left]
        element: quadratic
        size: 0.05
    conditions:
      - {on: base, displacement: [0.0, 0.0]}
      - {on: top, pressure: 5.0e7}
output:
  probes:
    - name: axis
      points: [[0.25, 0.0], [0.25, 0.1], [0.25, 0.2], [0.25, 0.3], [0.25, 0.4], [0.25, 0.5],
               [0.25, 0.6], [0.25, 0.7], [0.25, 0.8], [0.25, 0.9], [0.25, 1.0]]
